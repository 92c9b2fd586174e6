/* ThreadSanitizer sees only instrumented code and the pthread calls it
 * intercepts. GLib's locks are futexes in uninstrumented libglib, so every
 * field a GMutex guards (GST_OBJECT_LOCK, GAsyncQueue, pad stream locks)
 * would read as a race. Linked into a test binary of a -Db_sanitize=thread
 * build, these wrappers interpose GLib's lock functions, call the real ones
 * and tell TSan what they synchronise: nothing is suppressed, and a field
 * touched outside its lock is still reported.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdlib.h>
#include <glib.h>

void __tsan_acquire (void *addr);
void __tsan_release (void *addr);

/* The real function, looked up once; atomic, since two threads may be
 * first at once. */
#define REAL(name, ret, args) \
  static ret (*real_##name) args; \
  if (!__atomic_load_n (&real_##name, __ATOMIC_ACQUIRE)) { \
    ret (*found) args = (ret (*) args) dlsym (RTLD_NEXT, #name); \
    if (!found) \
      abort (); \
    __atomic_store_n (&real_##name, found, __ATOMIC_RELEASE); \
  }

void
g_mutex_lock (GMutex * m)
{
  REAL (g_mutex_lock, void, (GMutex *));
  real_g_mutex_lock (m);
  __tsan_acquire (m);
}

gboolean
g_mutex_trylock (GMutex * m)
{
  REAL (g_mutex_trylock, gboolean, (GMutex *));
  if (!real_g_mutex_trylock (m))
    return FALSE;
  __tsan_acquire (m);
  return TRUE;
}

void
g_mutex_unlock (GMutex * m)
{
  REAL (g_mutex_unlock, void, (GMutex *));
  __tsan_release (m);
  real_g_mutex_unlock (m);
}

void
g_rec_mutex_lock (GRecMutex * m)
{
  REAL (g_rec_mutex_lock, void, (GRecMutex *));
  real_g_rec_mutex_lock (m);
  __tsan_acquire (m);
}

gboolean
g_rec_mutex_trylock (GRecMutex * m)
{
  REAL (g_rec_mutex_trylock, gboolean, (GRecMutex *));
  if (!real_g_rec_mutex_trylock (m))
    return FALSE;
  __tsan_acquire (m);
  return TRUE;
}

void
g_rec_mutex_unlock (GRecMutex * m)
{
  REAL (g_rec_mutex_unlock, void, (GRecMutex *));
  __tsan_release (m);
  real_g_rec_mutex_unlock (m);
}

void
g_rw_lock_writer_lock (GRWLock * l)
{
  REAL (g_rw_lock_writer_lock, void, (GRWLock *));
  real_g_rw_lock_writer_lock (l);
  __tsan_acquire (l);
}

gboolean
g_rw_lock_writer_trylock (GRWLock * l)
{
  REAL (g_rw_lock_writer_trylock, gboolean, (GRWLock *));
  if (!real_g_rw_lock_writer_trylock (l))
    return FALSE;
  __tsan_acquire (l);
  return TRUE;
}

void
g_rw_lock_writer_unlock (GRWLock * l)
{
  REAL (g_rw_lock_writer_unlock, void, (GRWLock *));
  __tsan_release (l);
  real_g_rw_lock_writer_unlock (l);
}

void
g_rw_lock_reader_lock (GRWLock * l)
{
  REAL (g_rw_lock_reader_lock, void, (GRWLock *));
  real_g_rw_lock_reader_lock (l);
  __tsan_acquire (l);
}

gboolean
g_rw_lock_reader_trylock (GRWLock * l)
{
  REAL (g_rw_lock_reader_trylock, gboolean, (GRWLock *));
  if (!real_g_rw_lock_reader_trylock (l))
    return FALSE;
  __tsan_acquire (l);
  return TRUE;
}

void
g_rw_lock_reader_unlock (GRWLock * l)
{
  REAL (g_rw_lock_reader_unlock, void, (GRWLock *));
  __tsan_release (l);
  real_g_rw_lock_reader_unlock (l);
}

void
g_cond_wait (GCond * c, GMutex * m)
{
  REAL (g_cond_wait, void, (GCond *, GMutex *));
  __tsan_release (m);
  real_g_cond_wait (c, m);
  __tsan_acquire (m);
}

gboolean
g_cond_wait_until (GCond * c, GMutex * m, gint64 end_time)
{
  gboolean r;

  REAL (g_cond_wait_until, gboolean, (GCond *, GMutex *, gint64));
  __tsan_release (m);
  r = real_g_cond_wait_until (c, m, end_time);
  __tsan_acquire (m);
  return r;
}

void
g_bit_lock (volatile gint * address, gint lock_bit)
{
  REAL (g_bit_lock, void, (volatile gint *, gint));
  real_g_bit_lock (address, lock_bit);
  __tsan_acquire ((void *) address);
}

gboolean
g_bit_trylock (volatile gint * address, gint lock_bit)
{
  REAL (g_bit_trylock, gboolean, (volatile gint *, gint));
  if (!real_g_bit_trylock (address, lock_bit))
    return FALSE;
  __tsan_acquire ((void *) address);
  return TRUE;
}

void
g_bit_unlock (volatile gint * address, gint lock_bit)
{
  REAL (g_bit_unlock, void, (volatile gint *, gint));
  __tsan_release ((void *) address);
  real_g_bit_unlock (address, lock_bit);
}

void (g_pointer_bit_lock) (volatile void *address, gint lock_bit)
{
  REAL (g_pointer_bit_lock, void, (volatile void *, gint));
  real_g_pointer_bit_lock (address, lock_bit);
  __tsan_acquire ((void *) address);
}

void (g_pointer_bit_unlock) (volatile void *address, gint lock_bit)
{
  REAL (g_pointer_bit_unlock, void, (volatile void *, gint));
  __tsan_release ((void *) address);
  real_g_pointer_bit_unlock (address, lock_bit);
}

/* g_once_init_enter's fast path is an atomic load in the caller; the slow
 * path and the store are in libglib. */
gboolean (g_once_init_enter) (volatile void *location) {
  gboolean r;

  REAL (g_once_init_enter, gboolean, (volatile void *));
  r = real_g_once_init_enter (location);
  __tsan_acquire ((void *) location);
  return r;
}

void (g_once_init_leave) (volatile void *location, gsize result)
{
  REAL (g_once_init_leave, void, (volatile void *, gsize));
  __tsan_release ((void *) location);
  real_g_once_init_leave (location, result);
}

/* GAsyncQueue locks its mutex inside libglib, with direct calls the
 * wrappers above never see: a hand-off through a queue is annotated here. */
void
g_async_queue_push (GAsyncQueue * q, gpointer data)
{
  REAL (g_async_queue_push, void, (GAsyncQueue *, gpointer));
  __tsan_release (q);
  real_g_async_queue_push (q, data);
}

void
g_async_queue_push_front (GAsyncQueue * q, gpointer data)
{
  REAL (g_async_queue_push_front, void, (GAsyncQueue *, gpointer));
  __tsan_release (q);
  real_g_async_queue_push_front (q, data);
}

gpointer
g_async_queue_pop (GAsyncQueue * q)
{
  gpointer r;

  REAL (g_async_queue_pop, gpointer, (GAsyncQueue *));
  r = real_g_async_queue_pop (q);
  __tsan_acquire (q);
  return r;
}

gpointer
g_async_queue_try_pop (GAsyncQueue * q)
{
  gpointer r;

  REAL (g_async_queue_try_pop, gpointer, (GAsyncQueue *));
  r = real_g_async_queue_try_pop (q);
  __tsan_acquire (q);
  return r;
}

gpointer
g_async_queue_timeout_pop (GAsyncQueue * q, guint64 timeout)
{
  gpointer r;

  REAL (g_async_queue_timeout_pop, gpointer, (GAsyncQueue *, guint64));
  r = real_g_async_queue_timeout_pop (q, timeout);
  __tsan_acquire (q);
  return r;
}

/* GThreadPool hands each item to its thread through a GAsyncQueue inside
 * libglib: the item is released as it is pushed, acquired as the pool's
 * thread takes it (a trampoline around the pool's function). */
typedef struct
{
  GFunc func;
  gpointer user_data;
} PoolFunc;

static void
pool_trampoline (gpointer data, gpointer user_data)
{
  PoolFunc *pf = user_data;

  __tsan_acquire (data);
  pf->func (data, pf->user_data);
}

GThreadPool *
g_thread_pool_new (GFunc func, gpointer user_data, gint max_threads,
    gboolean exclusive, GError ** error)
{
  /* one per pool, kept for the process: pools are few */
  PoolFunc *pf = malloc (sizeof (PoolFunc));

  REAL (g_thread_pool_new, GThreadPool *, (GFunc, gpointer, gint, gboolean,
          GError **));
  if (!pf)
    abort ();
  pf->func = func;
  pf->user_data = user_data;
  return real_g_thread_pool_new (pool_trampoline, pf, max_threads, exclusive,
      error);
}

gboolean
g_thread_pool_push (GThreadPool * pool, gpointer data, GError ** error)
{
  REAL (g_thread_pool_push, gboolean, (GThreadPool *, gpointer, GError **));
  __tsan_release (data);
  return real_g_thread_pool_push (pool, data, error);
}
