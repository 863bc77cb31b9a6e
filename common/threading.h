#pragma once
// The one place that turns a --threads option into TBB's limit for the work that follows.
#include <tbb/global_control.h>

#include <memory>

namespace protofind {

// threads = 0: all cores. UsageError for a negative count. Keep the result alive while working.
std::unique_ptr<tbb::global_control> LimitThreads(int threads);

}  // namespace protofind
