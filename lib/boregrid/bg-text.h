/* boregrid: numbers as users type them and as JSON carries them.
 * Threads: thread-safe. Ownership: no allocation; repairs in place.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_TEXT_H
#define BG_TEXT_H

#include <boregrid/bg-status.h>

BG_BEGIN_DECLS

/* Parses @text as a plain decimal number ("0.02", "-1.5e-3"): no hex, no
 * "inf" or "nan", no white space or trailing characters, finite. For every
 * number a user types or a file carries; BG_E_INVALID otherwise, and
 * *@value untouched. */
BG_API BgStatus bg_parse_double (const char *text, double *value);

/* Repairs, in place, JSON text from json-glib 1.6, which writes a double
 * such as 1e17 as "1e+17.0" (no JSON parser takes it): the ".0" after an
 * exponent is dropped, outside strings only. Call it on the output of
 * json_generator_to_data() before printing it. */
BG_API void bg_json_repair_numbers (char *text);

BG_END_DECLS
#endif
