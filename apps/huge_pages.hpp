#pragma once
// Large allocations on transparent huge pages for the command-line tools.
//
// The flatteners' sparse factorizations allocate and touch gigabytes (the 10 M-face sheet's ABF++
// factor alone is several GB); with 4 KiB pages a quarter of their time went to page faults and
// TLB misses (measured: ABF++ at 1 M faces 17.1 s, 4.4 s of it system time; at 10 M 314 s, 90 s
// system). glibc puts its large (mmap'd) blocks on 2 MiB transparent huge pages when the tunable
// glibc.malloc.hugetlb=1 is set — 1 M faces: ABF++ 13.3 s, LSCM 6.4 s instead of 7.6 s. Tunables
// are read when a process starts, so the tools re-execute themselves once with it added to
// GLIBC_TUNABLES, when the kernel's THP mode is "madvise" (with "always" the kernel does it
// already; with "never" nothing can). UNFURL_HUGE_PAGES=0 keeps the process as it is. A library
// user gets the same with GLIBC_TUNABLES=glibc.malloc.hugetlb=1 in the environment; without it the
// library still advises the largest blocks, its sparse factorizations' (unfurl/core/huge_pages.hpp).

#include <string>

namespace unfurl::cli {

/// Re-executes the program (/proc/self/exe, the same arguments and environment) with
/// glibc.malloc.hugetlb=1 added to GLIBC_TUNABLES when that helps (see above); returns when it
/// does not, or when the re-execution fails (the run goes on with normal pages). Call first in
/// main, before threads or MPI start.
void useHugePagesForLargeAllocations(char** argv);

/// How this process allocates large blocks, for `unfurl version`: e.g. "transparent huge pages
/// (glibc.malloc.hugetlb=1)", "4 KiB pages (UNFURL_HUGE_PAGES=0)".
std::string largeAllocationPages();

}  // namespace unfurl::cli
