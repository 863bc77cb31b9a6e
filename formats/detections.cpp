#include "formats/detections.h"

#include <nlohmann/json.hpp>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/error.h"
#include "common/files.h"

namespace fs = std::filesystem;

namespace protofind {
namespace {

void CheckRotation(const Eigen::Matrix3d& r, const std::string& where) {
  if (!r.allFinite()) throw InputError(where + ": R holds a non-number");
  const double off = (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > 1e-4 || std::abs(r.determinant() - 1) > 1e-4) {
    throw InputError(where + ": R is not a rotation (|R R^T - I| = " + std::to_string(off) + ", det " + std::to_string(r.determinant()) + ")");
  }
}

std::vector<double> Numbers(const std::string& field, const std::string& where, const std::string& name, std::size_t n) {
  std::istringstream in(field);
  std::vector<double> v;
  std::string word;
  while (in >> word) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(word, &used));
      if (used != word.size()) throw std::invalid_argument(word);
    } catch (const std::exception&) {
      throw InputError(where + ": " + name + " holds '" + word + "', not a number");
    }
  }
  if (v.size() != n) throw InputError(where + ": " + name + " has " + std::to_string(v.size()) + " numbers, expected " + std::to_string(n));
  return v;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

int Whole(const std::string& s, const std::string& where, const std::string& name) {
  const double v = Numbers(s, where, name, 1)[0];
  if (std::floor(v) != v || v < 0 || v > 2e9) throw InputError(where + ": " + name + " must be a whole number >= 0");
  return int(v);
}

}  // namespace

std::vector<Detection> ReadDetections(const fs::path& path) {
  const std::string text = ReadFileBytes(path);
  std::istringstream in(text);
  std::string line;
  std::vector<Detection> out;
  int n = 0;
  bool csv = false, decided = false;
  while (std::getline(in, line)) {
    n++;
    const std::string where = path.string() + ":" + std::to_string(n);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (!decided) {
      decided = true;
      if (line.rfind("scene_id", 0) == 0) {
        csv = true;
        const auto h = SplitCsv(line);
        if (h.size() != 7 || h[4] != "R" || h[5] != "t" || h[6] != "time") {
          throw InputError(where + ": header must be scene_id,im_id,obj_id,score,R,t,time");
        }
        continue;
      }
      if (line[line.find_first_not_of(" \t")] != '{') throw InputError(where + ": neither a BOP CSV header nor a JSON object");
    }
    Detection d;
    d.line = n;
    if (csv) {
      const auto f = SplitCsv(line);
      if (f.size() != 7) throw InputError(where + ": " + std::to_string(f.size()) + " fields, expected 7 (scene_id,im_id,obj_id,score,R,t,time)");
      d.scene_id = Whole(f[0], where, "scene_id");
      d.im_id = Whole(f[1], where, "im_id");
      d.obj_id = Whole(f[2], where, "obj_id");
      d.score = Numbers(f[3], where, "score", 1)[0];
      const auto r = Numbers(f[4], where, "R", 9);
      for (int i = 0; i < 9; ++i) d.R(i / 3, i % 3) = r[std::size_t(i)];
      const auto t = Numbers(f[5], where, "t", 3);
      d.t_mm = {t[0], t[1], t[2]};
      d.time_s = Numbers(f[6], where, "time", 1)[0];
    } else {
      nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object()) throw InputError(where + ": not a JSON object");
      // match-online's stream also carries per-frame lines (hypotheses, times) and a summary.
      if (j.contains("type") && j["type"] != "detection") continue;
      try {
        d.scene_id = j.value("scene_id", 0);
        d.im_id = j.at("im_id").get<int>();
        d.obj_id = j.at("obj_id").get<int>();
        d.score = j.at("score").get<double>();
        const auto& r = j.at("R");
        if (!r.is_array() || r.size() != 9) throw InputError(where + ": R must be 9 numbers");
        for (int i = 0; i < 9; ++i) d.R(i / 3, i % 3) = r.at(std::size_t(i)).get<double>();
        if (j.contains("t_m")) {
          const auto& t = j.at("t_m");
          d.t_mm = 1000.0 * Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>());
        } else {
          const auto& t = j.at("t_mm");
          d.t_mm = Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>());
        }
        d.time_s = j.value("time_s", -1.0);
        if (j.contains("scale")) d.scale = j.at("scale").get<double>();
      } catch (const nlohmann::json::exception& e) {
        throw InputError(where + ": " + e.what());
      }
      if (d.scene_id < 0 || d.im_id < 0 || d.obj_id < 0) throw InputError(where + ": ids must be >= 0");
    }
    if (!std::isfinite(d.score) || !d.t_mm.allFinite()) throw InputError(where + ": score and t must be finite");
    CheckRotation(d.R, where);
    out.push_back(d);
  }
  return out;
}

std::string BopCsvLine(const Detection& d) {
  std::string s = std::to_string(d.scene_id) + "," + std::to_string(d.im_id) + "," + std::to_string(d.obj_id) + ",";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f,", d.score);
  s += buf;
  for (int i = 0; i < 9; ++i) {
    std::snprintf(buf, sizeof(buf), "%s%.9f", i ? " " : "", d.R(i / 3, i % 3));
    s += buf;
  }
  s += ",";
  for (int i = 0; i < 3; ++i) {
    std::snprintf(buf, sizeof(buf), "%s%.6f", i ? " " : "", d.t_mm[i]);
    s += buf;
  }
  std::snprintf(buf, sizeof(buf), ",%.6f", d.time_s);
  return s + buf;
}

void WriteBopCsv(const fs::path& path, const std::vector<Detection>& detections) {
  std::string text = "scene_id,im_id,obj_id,score,R,t,time\n";
  for (const auto& d : detections) text += BopCsvLine(d) + "\n";
  WriteFileAtomic(path, text);
}

}  // namespace protofind
