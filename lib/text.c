/* boregrid: numbers as users type them and as JSON carries them.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <errno.h>
#include <math.h>
#include <glib.h>

#include "boregrid/bg-text.h"

BgStatus
bg_parse_double (const char *text, double *value)
{
  const char *p = text;
  gboolean digits = FALSE;
  char *end;
  double v;

  if (text == NULL || value == NULL)
    return BG_E_INVALID;
  /* The shape first: strtod would take hex, inf, nan and leading blanks. */
  if (*p == '+' || *p == '-')
    p++;
  while (g_ascii_isdigit (*p)) {
    p++;
    digits = TRUE;
  }
  if (*p == '.') {
    p++;
    while (g_ascii_isdigit (*p)) {
      p++;
      digits = TRUE;
    }
  }
  if (!digits)
    return BG_E_INVALID;
  if (*p == 'e' || *p == 'E') {
    p++;
    if (*p == '+' || *p == '-')
      p++;
    if (!g_ascii_isdigit (*p))
      return BG_E_INVALID;
    while (g_ascii_isdigit (*p))
      p++;
  }
  if (*p != '\0')
    return BG_E_INVALID;
  errno = 0;
  v = g_ascii_strtod (text, &end);
  /* ERANGE on underflow too: 1e-400 is no number a user meant */
  if (errno != 0 || end != p || !isfinite (v))
    return BG_E_INVALID;
  *value = v;
  return BG_OK;
}

/* Outside strings only: a file name may well contain "e+17.0". */
void
bg_json_repair_numbers (char *text)
{
  char *r = text, *w = text;
  gboolean in_string = FALSE, in_exponent = FALSE;

  while (*r) {
    char c = *r;

    if (in_string) {
      if (c == '\\' && r[1]) {
        *w++ = *r++;
      } else if (c == '"') {
        in_string = FALSE;
      }
    } else if (c == '"') {
      in_string = TRUE;
      in_exponent = FALSE;
    } else if (c == 'e' || c == 'E') {
      /* in a number: after a digit, not inside a keyword like "true" */
      in_exponent = w > text && g_ascii_isdigit (w[-1]);
    } else if (in_exponent && c == '.' && r[1] == '0'
        && !g_ascii_isdigit (r[2])) {
      r += 2;
      in_exponent = FALSE;
      continue;
    } else if (!g_ascii_isdigit (c) && c != '+' && c != '-') {
      in_exponent = FALSE;
    }
    *w++ = *r++;
  }
  *w = '\0';
}
