#pragma once
// Reading the project's JSON files: parse errors and foreign or too-new files become InputErrors
// that name the file, what was found and what was expected.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace protofind {

// Parses the file. With `format` set, the document must be an object whose "format" is that
// value and whose "format_version" (when present) is at most `max_version`.
nlohmann::json ReadJsonFile(const std::filesystem::path& path, const std::string& format = "", int max_version = 1);

}  // namespace protofind
