/* boregrid: export and C++ linkage macros.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_VERSION_H
#define BG_VERSION_H

#ifdef __cplusplus
#define BG_BEGIN_DECLS extern "C" {
#define BG_END_DECLS }
#else
#define BG_BEGIN_DECLS
#define BG_END_DECLS
#endif

#if defined(BG_COMPILATION) && defined(__GNUC__)
#define BG_API __attribute__ ((visibility ("default")))
#else
#define BG_API
#endif

#endif
