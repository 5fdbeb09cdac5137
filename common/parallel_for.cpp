#include "common/parallel_for.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace xparam {

void parallel_for(int n, int threads, const std::function<void(int)>& work) {
  std::vector<std::exception_ptr> errors(static_cast<size_t>(std::max(n, 0)));
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int k = next++; k < n; k = next++) {
      try {
        work(k);
      } catch (...) {
        errors[static_cast<size_t>(k)] = std::current_exception();
      }
    }
  };
  const int t = std::max(1, std::min(threads, n));
  if (t == 1) {
    worker();
  } else {
    // t - 1 helpers; the calling thread works too instead of waiting.
    std::vector<std::thread> pool;
    for (int i = 1; i < t; ++i) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

void parallel_for_chunks(int n, int chunk_size, int threads,
                         const std::function<void(int, int, int)>& work) {
  if (chunk_size < 1) chunk_size = 1;
  if (threads <= 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  parallel_for(chunk_count(n, chunk_size), threads,
               [&](int c) { work(c * chunk_size, std::min(n, (c + 1) * chunk_size), c); });
}

void parallel_invoke(const std::vector<std::function<void()>>& tasks, int threads) {
  parallel_for(static_cast<int>(tasks.size()), threads,
               [&](int k) { tasks[static_cast<size_t>(k)](); });
}

}  // namespace xparam
