/* The Linux binaries need no glibc newer than 2.17 (RHEL and CentOS 7, Ubuntu 14.04 on; many
   simulation clusters and HIL rigs). glibc 2.29 gave exp, log, pow and log2 new symbol
   versions: the same code, without the old SVID error handling; a binary linked against a
   newer glibc asks for those (GLIBC_2.29) and does not load on an older one. Each call here
   asks for the function's first version instead, which every glibc keeps (GLIBC_2.2.5 on
   x86_64, GLIBC_2.17 on aarch64, its first glibc). The results are the same on this glibc
   (tests/test_platforms.py); `vdsiflc build` refuses a binary above the floor. The builder
   asks for it (-DFMU_GLIBC_FLOOR): a pinned version needs libm on the link line, which an
   importer that builds the sources itself may not give, and its binary is for its own machine
   anyway. Nothing changes where glibc is not the C library (mingw-w64, musl). Included by
   model.h. */
#ifndef GLIBC_FLOOR_H
#define GLIBC_FLOOR_H

#include <math.h>

#if defined(FMU_GLIBC_FLOOR) && defined(__GLIBC__) && defined(__x86_64__)
#define GLIBC_FLOOR_VERSION "GLIBC_2.2.5"
#elif defined(FMU_GLIBC_FLOOR) && defined(__GLIBC__) && defined(__aarch64__)
#define GLIBC_FLOOR_VERSION "GLIBC_2.17"
#endif

#ifdef GLIBC_FLOOR_VERSION
__asm__(".symver exp,exp@" GLIBC_FLOOR_VERSION);
__asm__(".symver log,log@" GLIBC_FLOOR_VERSION);
__asm__(".symver pow,pow@" GLIBC_FLOOR_VERSION);
__asm__(".symver log2,log2@" GLIBC_FLOOR_VERSION);
#endif

#endif /* GLIBC_FLOOR_H */
