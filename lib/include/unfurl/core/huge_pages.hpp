#pragma once
// Transparent huge pages for the large blocks the library fills itself.
//
// A flattening at millions of faces allocates and first touches gigabytes (the 10 M-face sheet's
// LSCM factor is ≈ 8 GB). With the kernel's 4 KiB pages every 4 KiB of it costs a page fault and
// the TLB covers little of it; on this project's 2-core VM a third of such a run was kernel time.
// Linux backs memory with 2 MiB pages where a program asks for it (madvise MADV_HUGEPAGE) when
// the kernel's THP mode is "madvise" (Debian's default), everywhere with "always", nowhere with
// "never". glibc does it for every large block with GLIBC_TUNABLES=glibc.malloc.hugetlb=1, which
// the unfurl tools set for themselves; a program embedding the library gets the advice on the
// blocks the library marks with adviseHugePages (its sparse factorizations' blocks, see
// docs/SCALING.md). UNFURL_HUGE_PAGES=0 in the environment turns the advice off.

#include <cstddef>
#include <string>

namespace unfurl {

/// Blocks smaller than this are not advised: they would hold no whole 2 MiB page or only one.
inline constexpr std::size_t kHugePageAdviceMinBytes = std::size_t(4) << 20;

/// The kernel's transparent huge page mode ("always", "madvise" or "never", from
/// /sys/kernel/mm/transparent_hugepage/enabled), or "" where it cannot be read (not Linux, a
/// kernel without THP). Read once; thread-safe.
const std::string& transparentHugePageMode();

/// Whether UNFURL_HUGE_PAGES is "0" in the environment: no huge-page advice, and the tools keep
/// glibc's default allocation. Thread-safe (reads the environment).
bool hugePagesOptedOut();

/// Whether adviseHugePages does anything in this process now: the mode is "madvise" and
/// !hugePagesOptedOut(). Thread-safe.
bool hugePageAdviceApplies();

/// Marks the whole 2 MiB pages inside [data, data + bytes) for transparent huge pages, when
/// hugePageAdviceApplies() and bytes >= kHugePageAdviceMinBytes; pages already touched stay as they
/// are, so call it before the block is first written. A hint: a refusal by the kernel is ignored.
/// The block stays owned (and freed) by whoever allocated it. Thread-safe.
void adviseHugePages(void* data, std::size_t bytes) noexcept;

}  // namespace unfurl
