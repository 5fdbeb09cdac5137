// A deterministic parallel loop over independent work items (part pairs, disk sides).
#pragma once

#include <functional>
#include <vector>

namespace xparam {

/// Runs work(k) for k = 0..n-1 on `threads` threads (1: in the calling thread). If some items
/// throw, the exception of the lowest k is rethrown after all have finished, so the error a
/// caller sees does not depend on scheduling.
void parallel_for(int n, int threads, const std::function<void(int)>& work);

/// The number of chunks of parallel_for_chunks.
inline int chunk_count(int n, int chunk_size) {
  return n <= 0 ? 0 : (n + chunk_size - 1) / chunk_size;
}

/// Runs work(begin, end, chunk) over the chunks [chunk * chunk_size, min(n, (chunk + 1) *
/// chunk_size)) of [0, n) on `threads` threads (<= 0: all cores), with parallel_for's exception
/// rule. The chunk boundaries do not depend on the thread count, so per-chunk results (partial
/// sums, counts) combined in chunk order do not either. For loops over many cheap items (faces,
/// vertices) where one task per item would cost more than the item.
void parallel_for_chunks(int n, int chunk_size, int threads,
                         const std::function<void(int, int, int)>& work);

/// Runs every task on `threads` threads, with parallel_for's rule: the exception of the first
/// failing task in list order is rethrown after all have finished.
void parallel_invoke(const std::vector<std::function<void()>>& tasks, int threads);

}  // namespace xparam
