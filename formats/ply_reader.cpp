#include "formats/ply_reader.h"

#include <bit>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <vector>

#include "common/error.h"

namespace protofind {
namespace {

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64, kNone };

Type ParseType(const std::string& t) {
  if (t == "char" || t == "int8") return Type::kInt8;
  if (t == "uchar" || t == "uint8") return Type::kUint8;
  if (t == "short" || t == "int16") return Type::kInt16;
  if (t == "ushort" || t == "uint16") return Type::kUint16;
  if (t == "int" || t == "int32") return Type::kInt32;
  if (t == "uint" || t == "uint32") return Type::kUint32;
  if (t == "float" || t == "float32") return Type::kFloat32;
  if (t == "double" || t == "float64") return Type::kFloat64;
  return Type::kNone;
}

std::size_t Size(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8: return 1;
    case Type::kInt16:
    case Type::kUint16: return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
    default: return 0;
  }
}

struct Property {
  std::string name;
  Type type = Type::kNone;
  bool list = false;
  Type count_type = Type::kNone;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

// Values from the body, in one of the three encodings.
class Body {
 public:
  Body(const std::string& bytes, std::size_t at, int format, const std::string& name) : b_(bytes), at_(at), format_(format), name_(name) {
    if (format_ == 0) text_.str(bytes.substr(at));
  }
  double Read(Type t) {
    if (format_ == 0) {
      double v;
      if (!(text_ >> v)) throw InputError(name_ + ": PLY body ends early or holds a non-number");
      return v;
    }
    const std::size_t n = Size(t);
    if (at_ + n > b_.size()) throw InputError(name_ + ": PLY body is truncated");
    unsigned char raw[8];
    std::memcpy(raw, b_.data() + at_, n);
    at_ += n;
    const bool big = format_ == 2;
    if (big != (std::endian::native == std::endian::big)) {
      for (std::size_t i = 0; i < n / 2; ++i) std::swap(raw[i], raw[n - 1 - i]);
    }
    switch (t) {
      case Type::kInt8: return double(std::int8_t(raw[0]));
      case Type::kUint8: return double(raw[0]);
      case Type::kInt16: { std::int16_t v; std::memcpy(&v, raw, 2); return v; }
      case Type::kUint16: { std::uint16_t v; std::memcpy(&v, raw, 2); return v; }
      case Type::kInt32: { std::int32_t v; std::memcpy(&v, raw, 4); return v; }
      case Type::kUint32: { std::uint32_t v; std::memcpy(&v, raw, 4); return v; }
      case Type::kFloat32: { float v; std::memcpy(&v, raw, 4); return v; }
      case Type::kFloat64: { double v; std::memcpy(&v, raw, 8); return v; }
      default: throw InputError(name_ + ": PLY property of unknown type");
    }
  }
  std::size_t remaining() const { return format_ == 0 ? b_.size() : b_.size() - at_; }

 private:
  const std::string& b_;
  std::size_t at_;
  int format_;  // 0 ascii, 1 little, 2 big
  std::string name_;
  std::istringstream text_;
};

}  // namespace

Mesh ReadPly(const std::string& bytes, const std::string& name) {
  if (bytes.compare(0, 3, "ply") != 0) throw InputError(name + ": not a PLY file (no 'ply' magic)");
  const auto end = bytes.find("end_header");
  if (end == std::string::npos) throw InputError(name + ": PLY header has no end_header");
  std::size_t body_at = bytes.find('\n', end);
  if (body_at == std::string::npos) throw InputError(name + ": PLY header is not terminated");
  body_at++;
  std::istringstream header(bytes.substr(0, end));
  std::string line;
  int format = -1;
  std::vector<Element> elements;
  int line_no = 0;
  while (std::getline(header, line)) {
    line_no++;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    const std::string where = name + ": PLY header line " + std::to_string(line_no);
    if (word == "format") {
      std::string f;
      ls >> f;
      format = f == "ascii" ? 0 : f == "binary_little_endian" ? 1 : f == "binary_big_endian" ? 2 : -1;
      if (format < 0) throw InputError(where + ": unknown format '" + f + "'");
    } else if (word == "element") {
      Element e;
      long long count = -1;
      ls >> e.name >> count;
      if (e.name.empty() || count < 0) throw InputError(where + ": element needs a name and a count");
      e.count = std::uint64_t(count);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw InputError(where + ": property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        p.list = true;
        p.count_type = ParseType(ct);
        p.type = ParseType(it);
        if (p.count_type == Type::kNone || p.type == Type::kNone) throw InputError(where + ": unknown list types '" + ct + " " + it + "'");
      } else {
        p.type = ParseType(t);
        ls >> p.name;
        if (p.type == Type::kNone) throw InputError(where + ": unknown property type '" + t + "'");
      }
      elements.back().properties.push_back(p);
    }
  }
  if (format < 0) throw InputError(name + ": PLY header has no format line");
  Body body(bytes, body_at, format, name);
  Mesh mesh;
  for (const Element& e : elements) {
    // Each item takes at least one byte (binary) or one character (ASCII): a count larger than
    // the bytes left is a damaged header, refused before allocating.
    if (e.count > body.remaining()) {
      throw InputError(name + ": PLY element '" + e.name + "' claims " + std::to_string(e.count) + " items, more than the file holds");
    }
    const bool vertex = e.name == "vertex", face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, ifaces = -1;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const auto& p = e.properties[i];
      if (vertex && !p.list && p.name == "x") ix = int(i);
      if (vertex && !p.list && p.name == "y") iy = int(i);
      if (vertex && !p.list && p.name == "z") iz = int(i);
      if (face && p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) ifaces = int(i);
    }
    if (vertex && (ix < 0 || iy < 0 || iz < 0)) throw InputError(name + ": PLY vertex element lacks x, y or z");
    if (vertex) mesh.vertices.reserve(e.count);
    std::vector<std::uint32_t> polygon;
    for (std::uint64_t k = 0; k < e.count; ++k) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < e.properties.size(); ++i) {
        const auto& p = e.properties[i];
        if (!p.list) {
          const double value = body.Read(p.type);
          if (int(i) == ix) v.x() = value;
          if (int(i) == iy) v.y() = value;
          if (int(i) == iz) v.z() = value;
          continue;
        }
        const double n = body.Read(p.count_type);
        if (!(n >= 0 && n <= 1e6)) throw InputError(name + ": PLY list of " + std::to_string(n) + " items in element '" + e.name + "'");
        polygon.clear();
        for (int j = 0; j < int(n); ++j) {
          const double idx = body.Read(p.type);
          if (int(i) == ifaces) {
            if (!(idx >= 0 && idx < 4294967295.0)) throw InputError(name + ": PLY face " + std::to_string(k) + " has index " + std::to_string(idx));
            polygon.push_back(std::uint32_t(idx));
          }
        }
        // Polygons become triangle fans.
        for (std::size_t j = 2; j < polygon.size(); ++j) mesh.faces.push_back({polygon[0], polygon[j - 1], polygon[j]});
      }
      if (vertex) mesh.vertices.push_back(v);
    }
  }
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (auto i : mesh.faces[f]) {
      if (i >= mesh.vertices.size()) throw InputError(name + ": PLY face " + std::to_string(f) + " names vertex " + std::to_string(i) + " of " + std::to_string(mesh.vertices.size()));
    }
  }
  return mesh;
}

}  // namespace protofind
