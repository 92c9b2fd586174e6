/* Fuzz target: the strict number parser every typed or carried number goes
 * through (positions, tool options, control lines), and the JSON number
 * repair.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <glib.h>

#include <boregrid/boregrid.h>

int LLVMFuzzerTestOneInput (const uint8_t * data, size_t size);

int
LLVMFuzzerTestOneInput (const uint8_t * data, size_t size)
{
  char *text = g_strndup ((const char *) data, size);
  size_t len = strlen (text);
  double v = NAN;

  if (bg_parse_double (text, &v) == BG_OK && !isfinite (v))
    abort ();
  /* repair only ever removes characters */
  bg_json_repair_numbers (text);
  if (strlen (text) > len)
    abort ();
  g_free (text);
  return 0;
}
