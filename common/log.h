#pragma once
// Logging goes to stderr (stdout carries results). Thin layer over spdlog so that the level and
// format are set in one place.
#include <spdlog/spdlog.h>

#include <string>

namespace protofind {

// level: trace, debug, info, warn, error, off. Throws a usage error on anything else.
void InitLogging(const std::string& level);

}  // namespace protofind

#define PF_LOG_DEBUG(...) ::spdlog::debug(__VA_ARGS__)
#define PF_LOG_INFO(...) ::spdlog::info(__VA_ARGS__)
#define PF_LOG_WARN(...) ::spdlog::warn(__VA_ARGS__)
#define PF_LOG_ERROR(...) ::spdlog::error(__VA_ARGS__)
