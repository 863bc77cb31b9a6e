#pragma once
// Reading the project's JSON files: parse errors and foreign or too-new files become InputErrors
// that name the file, what was found and what was expected. And writing JSON text.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace protofind {

// Parses the file. With `format` set, the document must be an object whose "format" is that
// value and whose "format_version" (when present) is at most `max_version`.
nlohmann::json ReadJsonFile(const std::filesystem::path& path, const std::string& format = "", int max_version = 1);

// `j` as text (`indent` as nlohmann's dump). Strings that are not valid UTF-8 (a file name in
// Latin-1, a damaged label) have their bad bytes replaced by U+FFFD: dump() would throw, and a
// run would end on the name of a frame.
std::string JsonText(const nlohmann::json& j, int indent = -1);

}  // namespace protofind
