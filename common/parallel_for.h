// A deterministic parallel loop over independent work items (part pairs, disk sides).
#pragma once

#include <functional>
#include <vector>

namespace xparam {

/// Runs work(k) for k = 0..n-1 on `threads` threads (1: in the calling thread). If some items
/// throw, the exception of the lowest k is rethrown after all have finished, so the error a
/// caller sees does not depend on scheduling.
void parallel_for(int n, int threads, const std::function<void(int)>& work);

/// Runs every task on `threads` threads, with parallel_for's rule: the exception of the first
/// failing task in list order is rethrown after all have finished.
void parallel_invoke(const std::vector<std::function<void()>>& tasks, int threads);

}  // namespace xparam
