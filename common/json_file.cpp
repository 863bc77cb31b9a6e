#include "common/json_file.h"

#include "common/error.h"
#include "common/files.h"

namespace protofind {

nlohmann::json ReadJsonFile(const std::filesystem::path& path, const std::string& format, int max_version) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(ReadFileBytes(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path.string() + ": not valid JSON (" + e.what() + ")");
  }
  if (format.empty()) return doc;
  if (!doc.is_object() || !doc.contains("format") || !doc["format"].is_string() || doc["format"] != format) {
    const std::string found = doc.is_object() && doc.contains("format") ? JsonText(doc["format"]) : "none";
    throw InputError(path.string() + ": not a " + format + " file (\"format\" is " + found + ", expected \"" + format + "\")");
  }
  if (doc.contains("format_version")) {
    if (!doc["format_version"].is_number_integer()) throw InputError(path.string() + ": \"format_version\" must be a whole number");
    const int v = doc["format_version"].get<int>();
    if (v > max_version) {
      throw InputError(path.string() + ": format_version " + std::to_string(v) + " is newer than this protofind reads (" +
                       std::to_string(max_version) + "); update protofind");
    }
  }
  return doc;
}

std::string JsonText(const nlohmann::json& j, int indent) { return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace); }

}  // namespace protofind
