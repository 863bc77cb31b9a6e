#include "common/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

#include "common/error.h"

namespace protofind {

void InitLogging(const std::string& level) {
  static const auto logger = [] {
    auto l = spdlog::stderr_color_mt("protofind");
    l->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
    return l;
  }();
  spdlog::set_default_logger(logger);
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") {
    throw UsageError("--log-level: '" + level +
                     "' is not a level; expected trace, debug, info, warn, error or off");
  }
  spdlog::set_level(parsed);
}

}  // namespace protofind
