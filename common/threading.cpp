#include "common/threading.h"

#include <algorithm>
#include <thread>

#include "common/error.h"

namespace protofind {

std::unique_ptr<tbb::global_control> LimitThreads(int threads) {
  if (threads < 0) throw UsageError("--threads: " + std::to_string(threads) + " must be >= 0 (0: all cores)");
  const int n = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(n));
}

}  // namespace protofind
