/* A replay-and-mutate driver for the fuzz targets, for builds without
 * libFuzzer (gcc): runs every input of the corpus directories, then a
 * bounded number of deterministic mutations of them. Under ASan and UBSan a
 * crash, leak or undefined behaviour fails the run.
 *
 *   fuzz-TARGET [--iterations N] [--seed S] CORPUS_DIR...
 *
 * With clang, -Dfuzzing=enabled builds the same targets against libFuzzer
 * instead (tests/fuzz/meson.build).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <glib.h>

int LLVMFuzzerTestOneInput (const uint8_t * data, size_t size);

/* Mutated inputs stay small: the targets parse, they are not benchmarks. */
#define MAX_INPUT_BYTES (256 * 1024)

static guint64 rng_state;

static guint64
next (void)
{
  /* xorshift64*: deterministic for a given --seed, so a failure replays */
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return rng_state * 2685821657736338717ULL;
}

static gsize
below (gsize n)
{
  return n ? next () % n : 0;
}

/* Bytes that parsers of numbers, JSON, key files, YAML and images care for. */
static const guint8 interesting[] = {
  0x00, 0xff, 0x7f, 0x80, 0x01, 0xd8, 0xd9, 0xda, 0xc0, '0', '9', '.', 'e',
  '-', '+', '\n', '\r', '"', '\\', '=', '[', ']', '{', '}', ':', ' ', '%',
};

static void
insert (GByteArray * buf, gsize pos, const guint8 * data, gsize n)
{
  gsize tail = buf->len - pos;

  g_byte_array_set_size (buf, buf->len + n);
  memmove (buf->data + pos + n, buf->data + pos, tail);
  memcpy (buf->data + pos, data, n);
}

static void
mutate (GByteArray * buf, const GPtrArray * corpus)
{
  guint rounds = 1 + below (4), r;

  for (r = 0; r < rounds; r++) {
    gsize len = buf->len, pos = below (len + 1), n;

    switch (below (7)) {
      case 0:                  /* flip a bit */
        if (len)
          buf->data[below (len)] ^= 1u << below (8);
        break;
      case 1:                  /* an interesting byte */
        if (len)
          buf->data[below (len)] = interesting[below (sizeof interesting)];
        break;
      case 2:                  /* delete a run */
        /* MIN() evaluates its arguments twice: draw once */
        n = 1 + below (16);
        n = MIN (len - MIN (pos, len), n);
        if (pos < len)
          g_byte_array_remove_range (buf, pos, n);
        break;
      case 3:                  /* duplicate a run */
        if (len && len < MAX_INPUT_BYTES / 2) {
          gsize from = below (len);
          guint8 *copy;

          n = 1 + below (64);
          n = MIN (len - from, n);
          copy = g_memdup2 (buf->data + from, n);
          insert (buf, pos, copy, n);
          g_free (copy);
        }
        break;
      case 4:                  /* cut the end */
        g_byte_array_set_size (buf, pos);
        break;
      case 5:                  /* random bytes */
        if (len < MAX_INPUT_BYTES) {
          guint8 b[8];
          gsize i;

          n = 1 + below (sizeof b);
          for (i = 0; i < n; i++)
            b[i] = next ();
          insert (buf, pos, b, n);
        }
        break;
      default:{                /* splice another input's tail */
        const GBytes *other = g_ptr_array_index (corpus,
            below (corpus->len));
        gsize olen;
        const guint8 *odata = g_bytes_get_data ((GBytes *) other, &olen);
        gsize from = below (olen);

        g_byte_array_set_size (buf, pos);
        g_byte_array_append (buf, odata + from, MIN (olen - from,
                MAX_INPUT_BYTES - pos));
        break;
      }
    }
  }
}

static void
load_dir (const char *dir, GPtrArray * corpus)
{
  GDir *d = g_dir_open (dir, 0, NULL);
  const char *name;

  if (!d) {
    fprintf (stderr, "fuzz: cannot open corpus %s\n", dir);
    exit (2);
  }
  while ((name = g_dir_read_name (d))) {
    char *path = g_build_filename (dir, name, NULL);
    gchar *data;
    gsize len;

    if (g_file_get_contents (path, &data, &len, NULL))
      g_ptr_array_add (corpus, g_bytes_new_take (data, len));
    g_free (path);
  }
  g_dir_close (d);
}

int
main (int argc, char **argv)
{
  gint64 iterations = 1000, seed = 1, i;
  GPtrArray *corpus = g_ptr_array_new_with_free_func (
      (GDestroyNotify) g_bytes_unref);
  const char *name = g_path_get_basename (argv[0]);
  int a;

  for (a = 1; a < argc; a++) {
    if (!strcmp (argv[a], "--iterations") && a + 1 < argc)
      iterations = g_ascii_strtoll (argv[++a], NULL, 10);
    else if (!strcmp (argv[a], "--seed") && a + 1 < argc)
      seed = g_ascii_strtoll (argv[++a], NULL, 10);
    else
      load_dir (argv[a], corpus);
  }
  if (corpus->len == 0 || iterations < 0) {
    fprintf (stderr, "usage: %s [--iterations N] [--seed S] CORPUS_DIR...\n",
        name);
    return 2;
  }
  rng_state = 0x9e3779b97f4a7c15ULL ^ (guint64) seed;

  for (i = 0; i < (gint64) corpus->len; i++) {
    gsize len;
    const guint8 *data = g_bytes_get_data (g_ptr_array_index (corpus, i),
        &len);

    LLVMFuzzerTestOneInput (data, len);
  }
  for (i = 0; i < iterations; i++) {
    GBytes *seed_input = g_ptr_array_index (corpus, i % corpus->len);
    gsize len;
    const guint8 *data = g_bytes_get_data (seed_input, &len);
    GByteArray *buf = g_byte_array_sized_new (len);

    g_byte_array_append (buf, data, len);
    mutate (buf, corpus);
    LLVMFuzzerTestOneInput (buf->data, buf->len);
    g_byte_array_unref (buf);
  }
  /* the closing line the README's figure comes from */
  printf ("%s: %u corpus inputs and %" G_GINT64_FORMAT " mutations run, "
      "seed %" G_GINT64_FORMAT "\n", name, corpus->len, iterations, seed);
  g_ptr_array_unref (corpus);
  g_free ((char *) name);
  return 0;
}
