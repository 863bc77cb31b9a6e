#include "formats/mesh_io.h"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "formats/ply_reader.h"

namespace fs = std::filesystem;

namespace protofind {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// Metres per unit for a unit name or a plain number; 0 when the text is neither.
double ParseUnits(const std::string& text) {
  static const std::map<std::string, double> kNamed = {
      {"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}, {"in", 0.0254}, {"ft", 0.3048}};
  if (auto it = kNamed.find(text); it != kNamed.end()) return it->second;
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && v > 0.0 && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  return 0.0;
}

bool IsAxisName(const std::string& a) {
  return a == "+x" || a == "-x" || a == "+y" || a == "-y" || a == "+z" || a == "-z";
}

// The rotation that takes the named file axis to +z, turning the least (a right-handed frame).
Eigen::Matrix3d RotationTakingAxisToZ(const std::string& axis) {
  Eigen::Matrix3d r;
  if (axis == "+z") r.setIdentity();
  else if (axis == "-z") r << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  else if (axis == "+y") r << 1, 0, 0, 0, 0, -1, 0, 1, 0;   // (x,y,z) -> (x,-z,y)
  else if (axis == "-y") r << 1, 0, 0, 0, 0, 1, 0, -1, 0;   // (x,y,z) -> (x,z,-y)
  else if (axis == "+x") r << 0, 0, -1, 0, 1, 0, 1, 0, 0;   // (x,y,z) -> (-z,y,x)
  else r << 0, 0, 1, 0, 1, 0, -1, 0, 0;                     // -x: (x,y,z) -> (z,y,-x)
  return r;
}

template <typename T>
bool Meta(const aiScene* scene, const char* key, T* value) {
  return scene->mMetaData != nullptr && scene->mMetaData->Get(key, *value);
}

}  // namespace

void MeshLoadOptions::Check() const {
  if (units != "auto" && ParseUnits(units) == 0.0) {
    throw UsageError("units: '" + units +
                     "' is not a unit; expected auto, m, cm, mm, in, ft or metres per unit (> 0)");
  }
  if (up_axis != "auto" && !IsAxisName(up_axis)) {
    throw UsageError("up_axis: '" + up_axis + "' is not an axis; expected auto, +x, -x, +y, -y, +z or -z");
  }
  if (max_file_bytes == 0) throw UsageError("max_file_bytes: must be > 0");
  if (max_triangles == 0) throw UsageError("max_triangles: must be > 0");
}

nlohmann::json MeshLoadReport::ToJson() const {
  return {{"file", file},
          {"format", format},
          {"metres_per_unit", metres_per_unit},
          {"units_from", units_from},
          {"up_axis", up_axis},
          {"up_axis_from", up_axis_from},
          {"z_shift_m", z_shift_m},
          {"input_meshes", input_meshes},
          {"triangles", triangles},
          {"vertices", vertices},
          {"warnings", warnings}};
}

bool IsMeshFileExtension(const std::string& extension) {
  static const char* kExt[] = {".obj", ".ply", ".stl", ".off", ".gltf", ".glb", ".dae",
                               ".fbx", ".3ds", ".x3d", ".3mf", ".blend", ".lwo", ".ms3d"};
  const std::string e = Lower(extension);
  return std::any_of(std::begin(kExt), std::end(kExt), [&](const char* k) { return e == k; });
}

namespace {

// What assimp gives for a file: the triangles of its meshes (node transforms applied), how many
// meshes, and the unit and up axis the file states (0 and "" where it states none).
struct Imported {
  Mesh mesh;
  std::size_t input_meshes = 0;
  double file_units = 0.0;
  std::string file_up;
};

Imported ImportWithAssimp(const std::string& name, const std::string& fmt, const MeshLoadOptions& options) {
  Imported out;
  Mesh& mesh = out.mesh;
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(name, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (scene == nullptr) {
    const std::string why = importer.GetErrorString();
    throw InputError(name + ": cannot be read as a mesh (" + why + ")" +
                     (why.find("bad_alloc") != std::string::npos ? ": it needs far more memory than a file of its size should, a damaged count?" : ""));
  }
  out.input_meshes = scene->mNumMeshes;
  std::size_t triangles = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* in = scene->mMeshes[m];
    if (in->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) triangles += in->mNumFaces;
  }
  if (triangles > options.max_triangles) {
    throw InputError(name + ": " + std::to_string(triangles) + " triangles, over the limit of " + std::to_string(options.max_triangles) +
                     " (max_triangles)");
  }
  mesh.faces.reserve(triangles);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* in = scene->mMeshes[m];
    if (!(in->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
    for (unsigned v = 0; v < in->mNumVertices; ++v) {
      const aiVector3D& p = in->mVertices[v];
      mesh.vertices.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < in->mNumFaces; ++f) {
      const aiFace& face = in->mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh.faces.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  if (fmt == ".gltf" || fmt == ".glb" || fmt == ".dae") {
    out.file_units = 1.0;
    out.file_up = "+y";
  } else if (fmt == ".3ds") {
    out.file_up = "+y";
  } else if (fmt == ".fbx") {
    double unit_cm = 0.0;
    float unit_cm_f = 0.0f;
    if (Meta(scene, "UnitScaleFactor", &unit_cm) && unit_cm > 0) out.file_units = unit_cm / 100.0;
    else if (Meta(scene, "UnitScaleFactor", &unit_cm_f) && unit_cm_f > 0) out.file_units = unit_cm_f / 100.0;
    int up = -1, sign = 1;
    if (Meta(scene, "UpAxis", &up) && up >= 0 && up <= 2) {
      Meta(scene, "UpAxisSign", &sign);
      out.file_up = std::string(sign < 0 ? "-" : "+") + "xyz"[up];
    }
  }
  return out;
}

// The bytes of an import (or of its error) as the child process sends them.
void PutBytes(std::string* out, const void* data, std::size_t n) { out->append(static_cast<const char*>(data), n); }
template <class T>
void PutValue(std::string* out, T v) {
  PutBytes(out, &v, sizeof v);
}
std::string Encode(const Imported& m) {
  std::string out;
  PutValue<std::uint8_t>(&out, 0);
  PutValue<std::uint64_t>(&out, m.input_meshes);
  PutValue<double>(&out, m.file_units);
  PutValue<std::uint64_t>(&out, m.file_up.size());
  PutBytes(&out, m.file_up.data(), m.file_up.size());
  PutValue<std::uint64_t>(&out, m.mesh.vertices.size());
  for (const auto& v : m.mesh.vertices) PutBytes(&out, v.data(), 3 * sizeof(double));
  PutValue<std::uint64_t>(&out, m.mesh.faces.size());
  for (const auto& f : m.mesh.faces) PutBytes(&out, f.data(), 3 * sizeof(std::uint32_t));
  return out;
}
std::string EncodeError(const std::string& message) {
  std::string out;
  PutValue<std::uint8_t>(&out, 1);
  PutValue<std::uint64_t>(&out, message.size());
  PutBytes(&out, message.data(), message.size());
  return out;
}

// Reads what Encode wrote; false when the bytes run short (the child died while writing).
bool Decode(const std::string& in, Imported* m, std::string* error) {
  std::size_t at = 0;
  auto take = [&](void* to, std::size_t n) {
    if (in.size() - at < n) return false;
    std::memcpy(to, in.data() + at, n);
    at += n;
    return true;
  };
  auto take_string = [&](std::string* s) {
    std::uint64_t n = 0;
    if (!take(&n, sizeof n) || in.size() - at < n) return false;
    s->assign(in.data() + at, n);
    at += n;
    return true;
  };
  std::uint8_t status = 0;
  if (!take(&status, 1)) return false;
  if (status == 1) return take_string(error);
  std::uint64_t meshes = 0, vertices = 0, faces = 0;
  if (!take(&meshes, sizeof meshes) || !take(&m->file_units, sizeof m->file_units) || !take_string(&m->file_up) || !take(&vertices, sizeof vertices)) return false;
  if (vertices > (in.size() - at) / (3 * sizeof(double))) return false;
  m->input_meshes = meshes;
  m->mesh.vertices.resize(vertices);
  for (auto& v : m->mesh.vertices) take(v.data(), 3 * sizeof(double));
  if (!take(&faces, sizeof faces) || faces > (in.size() - at) / (3 * sizeof(std::uint32_t))) return false;
  m->mesh.faces.resize(faces);
  for (auto& f : m->mesh.faces) take(f.data(), 3 * sizeof(std::uint32_t));
  return at == in.size();
}

// ImportWithAssimp in a child process. A damaged file can make assimp abort (an assertion in its
// triangulation: OFF files with a few bytes overwritten), allocate until memory runs out (COLLADA:
// two minutes to bad_alloc) or read out of bounds: the child's death, or its silence past
// `timeout_s`, becomes an InputError naming the file, and this process (a build of many models, a
// night's job) goes on. The child only runs assimp and writes to the pipe: no threads, locks or
// output of this process are used there. It ignores SIGINT and SIGTERM (this process stops at
// its own pace: a Ctrl-C must not read as a damaged file), dies with this process, and may map
// 2 GiB and 32 bytes per byte of file beyond what it inherits (the COLLADA copy that allocated
// for two minutes now meets bad_alloc at once, the machine's memory untouched).
Imported ImportIsolated(const std::string& name, const std::string& fmt, const MeshLoadOptions& options, std::uint64_t file_bytes) {
  // Two minutes and a second per 100 kB: a file at the size limit may take its time; one that
  // sends assimp astray is given up on.
  const double timeout_s = 120.0 + double(file_bytes) / 1e5;
  int fds[2];
  if (pipe(fds) != 0) throw InputError(name + ": cannot start the mesh reader (pipe: " + std::strerror(errno) + ")");
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    throw InputError(name + ": cannot start the mesh reader (fork: " + std::strerror(errno) + ")");
  }
  if (pid == 0) {  // the child
    // Only its own pipe stays open: another thread's reader, started while this one forked, must
    // see its own pipe's end when its child ends, not when this one does.
    close(fds[0]);
    const unsigned keep = unsigned(fds[1]);
    if (keep > 3) close_range(3, keep - 1, 0);
    close_range(keep + 1, ~0u, 0);
    signal(SIGINT, SIG_IGN);
    signal(SIGTERM, SIG_IGN);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    // Memory: what this process had mapped, and 2 GiB and 32 bytes per byte of file more.
    long pages = 0;
    if (FILE* statm = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(statm, "%ld", &pages) != 1) pages = 0;
      std::fclose(statm);
    }
    if (pages > 0) {
      const rlim_t limit = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE)) + (rlim_t(2) << 30) + 32 * rlim_t(file_bytes);
      const rlimit r{limit, limit};
      setrlimit(RLIMIT_AS, &r);
    }
    std::string bytes;
    try {
      bytes = Encode(ImportWithAssimp(name, fmt, options));
    } catch (const std::exception& e) {
      bytes = EncodeError(e.what());
    }
    for (std::size_t at = 0; at < bytes.size();) {
      const ssize_t n = write(fds[1], bytes.data() + at, bytes.size() - at);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) _exit(2);
      at += std::size_t(n);
    }
    _exit(0);
  }
  close(fds[1]);
  std::string received;
  bool timed_out = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  char buffer[1 << 16];
  for (;;) {
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = poll(&p, 1, int(std::min(left * 1000 + 1, 60000.0)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    const ssize_t n = read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of file: the child is done (or dead)
    received.append(buffer, std::size_t(n));
  }
  close(fds[0]);
  if (timed_out) kill(pid, SIGKILL);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    throw InputError(name + ": the mesh reader (assimp) did not finish in " + std::to_string(int(timeout_s)) + " s: a damaged file?");
  }
  if (WIFSIGNALED(status)) {
    throw InputError(name + ": the mesh reader (assimp) failed on it (" + strsignal(WTERMSIG(status)) + "): a damaged or unsupported file");
  }
  Imported out;
  std::string error;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !Decode(received, &out, &error)) {
    throw InputError(name + ": the mesh reader (assimp) stopped without a result: a damaged or unsupported file");
  }
  if (!error.empty()) throw InputError(error);
  return out;
}

}  // namespace

LoadedMesh LoadMesh(const fs::path& path, const MeshLoadOptions& options) {
  options.Check();
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(name + ": no such file");
  if (!fs::is_regular_file(path, ec)) throw InputError(name + ": not a regular file");
  const auto bytes = fs::file_size(path, ec);
  if (ec) throw InputError(name + ": cannot read its size (" + ec.message() + ")");
  if (bytes > options.max_file_bytes) {
    throw InputError(name + ": file is " + std::to_string(bytes) + " bytes, over the limit of " +
                     std::to_string(options.max_file_bytes) + " (max_file_bytes)");
  }
  if (bytes == 0) throw InputError(name + ": file is empty");

  LoadedMesh out;
  MeshLoadReport& report = out.report;
  report.file = name;
  report.format = Lower(path.extension().string());
  const std::string& fmt = report.format;
  Mesh& mesh = out.mesh;
  // What the file states about its unit and up axis. COLLADA and 3DS arrive already converted by
  // the importer to metres (COLLADA) and +y up.
  double file_units = 0.0;
  std::string file_up;
  if (fmt == ".ply") {
    mesh = ReadPly(ReadFileBytes(path), name);
    report.input_meshes = 1;
    if (mesh.faces.size() > options.max_triangles) {
      throw InputError(name + ": " + std::to_string(mesh.faces.size()) + " triangles, over the limit of " +
                       std::to_string(options.max_triangles) + " (max_triangles)");
    }
  } else {
    Imported imported = ImportIsolated(name, fmt, options, bytes);
    mesh = std::move(imported.mesh);
    report.input_meshes = imported.input_meshes;
    file_units = imported.file_units;
    file_up = imported.file_up;
  }

  if (options.units != "auto") {
    report.metres_per_unit = ParseUnits(options.units);
    report.units_from = "option";
    if (fmt == ".dae") {
      report.warnings.push_back("COLLADA units are applied by the importer; --units scales on top of them");
    }
  } else if (file_units > 0.0) {
    report.metres_per_unit = file_units;
    report.units_from = "file";
  } else {
    report.metres_per_unit = 1.0;
    report.units_from = "default";
  }
  if (options.up_axis != "auto") {
    report.up_axis = options.up_axis;
    report.up_axis_from = "option";
  } else if (!file_up.empty()) {
    report.up_axis = file_up;
    report.up_axis_from = "file";
  } else {
    report.up_axis = "+z";
    report.up_axis_from = "default";
  }

  const Eigen::Matrix3d rotation = RotationTakingAxisToZ(report.up_axis) * report.metres_per_unit;
  for (auto& v : mesh.vertices) v = rotation * v;

  ValidateMesh(mesh, name);
  if (options.rest_on_plane) {
    const double min_z = BoundingBox(mesh).min.z();
    for (auto& v : mesh.vertices) v.z() -= min_z;
    report.z_shift_m = -min_z;
  }
  report.triangles = mesh.faces.size();
  report.vertices = mesh.vertices.size();
  return out;
}

// ---------------------------------------------------------------------------------------------
// Writing

namespace {

void WriteObj(std::ostream& os, const std::vector<Eigen::Vector3d>& v, const Mesh& mesh) {
  os << "# written by protofind\n";
  char line[128];
  for (const auto& p : v) {
    std::snprintf(line, sizeof(line), "v %.9g %.9g %.9g\n", p.x(), p.y(), p.z());
    os << line;
  }
  for (const auto& f : mesh.faces) os << "f " << f[0] + 1 << ' ' << f[1] + 1 << ' ' << f[2] + 1 << '\n';
}

void WriteOff(std::ostream& os, const std::vector<Eigen::Vector3d>& v, const Mesh& mesh) {
  os << "OFF\n" << v.size() << ' ' << mesh.faces.size() << " 0\n";
  char line[128];
  for (const auto& p : v) {
    std::snprintf(line, sizeof(line), "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
    os << line;
  }
  for (const auto& f : mesh.faces) os << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
}

template <typename T>
void Put(std::ostream& os, T value) {
  os.write(reinterpret_cast<const char*>(&value), sizeof(T));  // little-endian host
}

void WritePly(std::ostream& os, const std::vector<Eigen::Vector3d>& v, const Mesh& mesh) {
  os << "ply\nformat binary_little_endian 1.0\ncomment written by protofind\n"
     << "element vertex " << v.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
     << "element face " << mesh.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& p : v) {
    Put(os, float(p.x()));
    Put(os, float(p.y()));
    Put(os, float(p.z()));
  }
  for (const auto& f : mesh.faces) {
    Put(os, std::uint8_t(3));
    for (auto i : f) Put(os, std::int32_t(i));
  }
}

void WriteStl(std::ostream& os, const std::vector<Eigen::Vector3d>& v, const Mesh& mesh) {
  char header[80] = {};
  std::snprintf(header, sizeof(header), "binary STL written by protofind");
  os.write(header, 80);
  Put(os, std::uint32_t(mesh.faces.size()));
  for (const auto& f : mesh.faces) {
    Eigen::Vector3d n = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]);
    if (n.norm() > 0) n.normalize();
    for (int k = 0; k < 3; ++k) Put(os, float(n[k]));
    for (auto i : f)
      for (int k = 0; k < 3; ++k) Put(os, float(v[i][k]));
    Put(os, std::uint16_t(0));
  }
}

// Builds an assimp scene holding one mesh, for the formats assimp writes.
std::unique_ptr<aiScene> MakeScene(const std::vector<Eigen::Vector3d>& v, const Mesh& mesh) {
  auto scene = std::make_unique<aiScene>();
  scene->mRootNode = new aiNode("root");
  scene->mRootNode->mNumMeshes = 1;
  scene->mRootNode->mMeshes = new unsigned[1]{0};
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene->mNumMeshes = 1;
  scene->mMeshes = new aiMesh*[1]{new aiMesh()};
  aiMesh* m = scene->mMeshes[0];
  m->mName = "model";
  m->mMaterialIndex = 0;
  m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  m->mNumVertices = static_cast<unsigned>(v.size());
  m->mVertices = new aiVector3D[v.size()];
  for (std::size_t i = 0; i < v.size(); ++i) {
    m->mVertices[i] = aiVector3D(ai_real(v[i].x()), ai_real(v[i].y()), ai_real(v[i].z()));
  }
  m->mNumFaces = static_cast<unsigned>(mesh.faces.size());
  m->mFaces = new aiFace[mesh.faces.size()];
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    m->mFaces[i].mNumIndices = 3;
    m->mFaces[i].mIndices = new unsigned[3]{mesh.faces[i][0], mesh.faces[i][1], mesh.faces[i][2]};
  }
  return scene;
}

std::string ReplaceOnce(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

}  // namespace

void WriteMesh(const fs::path& path, const Mesh& mesh, const MeshWriteOptions& options) {
  const std::string ext = Lower(path.extension().string());
  if (!(options.metres_per_unit > 0.0)) throw UsageError("metres_per_unit: must be > 0");
  if (options.up_axis != "+z" && options.up_axis != "+y") {
    throw UsageError("up_axis: writing supports +z or +y, got '" + options.up_axis + "'");
  }
  // Canonical -> file convention: scale to file units, then rotate +z onto the file's up axis.
  double units = options.metres_per_unit;
  std::string up = options.up_axis;
  if (ext == ".glb" || ext == ".gltf") {
    units = 1.0;
    up = "+y";
  } else if (ext == ".fbx") {
    units = 0.01;  // assimp writes UnitScaleFactor 1 (centimetres)
    up = "+y";     // and UpAxis 1 (+y)
  }
  const Eigen::Matrix3d to_file = RotationTakingAxisToZ(up).transpose() / units;
  std::vector<Eigen::Vector3d> v(mesh.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = to_file * mesh.vertices[i];

  if (path.has_parent_path()) EnsureDirectory(path.parent_path());
  AtomicOutput out(path);
  if (ext == ".obj" || ext == ".off" || ext == ".ply" || ext == ".stl") {
    std::ofstream os(out.temp_path(), std::ios::binary);
    if (!os) throw OutputError(path.string() + ": cannot open for writing");
    if (ext == ".obj") WriteObj(os, v, mesh);
    else if (ext == ".off") WriteOff(os, v, mesh);
    else if (ext == ".ply") WritePly(os, v, mesh);
    else WriteStl(os, v, mesh);
    os.flush();
    if (!os) throw OutputError(path.string() + ": write failed");
  } else {
    std::string format_id;
    if (ext == ".glb") format_id = "glb2";
    else if (ext == ".gltf") format_id = "gltf2";
    else if (ext == ".dae") format_id = "collada";
    else if (ext == ".fbx") format_id = "fbxa";  // assimp's binary FBX does not read back
    else throw UsageError(path.string() + ": cannot write meshes as '" + ext +
                          "'; expected .obj .ply .stl .off .glb .gltf .dae or .fbx");
    const auto scene = MakeScene(v, mesh);
    Assimp::Exporter exporter;
    // A glTF writes its buffer beside itself under the file's own stem; write under the final
    // name in a private folder (removed on the way out), then move the pieces.
    const AtomicOutput stage_dir(path);
    const fs::path& stage = stage_dir.temp_path();
    EnsureDirectory(stage);
    const fs::path staged = stage / path.filename();
    if (exporter.Export(scene.get(), format_id, staged.string()) != AI_SUCCESS) {
      throw OutputError(path.string() + ": assimp could not write it (" + exporter.GetErrorString() + ")");
    }
    if (ext == ".dae" || ext == ".fbx") {
      std::string text = ReadFileBytes(staged);
      if (ext == ".dae") {
        // assimp always declares metres and Y up; state what the coordinates really are.
        text = ReplaceOnce(text, "meter=\"1\"", "meter=\"" + std::to_string(units) + "\"");
        if (up == "+z") text = ReplaceOnce(text, "<up_axis>Y_UP</up_axis>", "<up_axis>Z_UP</up_axis>");
      }
      // Fixed timestamps, so that the bytes depend on the mesh alone.
      static const std::regex kDaeTime("<(created|modified)>[^<]*</(created|modified)>");
      text = std::regex_replace(text, kDaeTime, "<$1>2000-01-01T00:00:00</$2>");
      static const std::regex kFbxTime("(CreationTimeStamp:\\s*\\{[^}]*?Year: )\\d+([^}]*?Month: )\\d+([^}]*?Day: )\\d+"
                                       "([^}]*?Hour: )\\d+([^}]*?Minute: )\\d+([^}]*?Second: )\\d+");
      text = std::regex_replace(text, kFbxTime, "$012000$021$031$040$050$060");
      WriteFileAtomic(staged, text);
    }
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(stage)) {
      if (entry.path().filename() == path.filename()) continue;
      fs::rename(entry.path(), path.parent_path() / entry.path().filename(), ec);
      if (ec) throw OutputError(entry.path().string() + ": cannot move into place (" + ec.message() + ")");
    }
    fs::rename(staged, out.temp_path(), ec);
    if (ec) throw OutputError(path.string() + ": cannot move into place (" + ec.message() + ")");
  }
  out.Commit();
}

}  // namespace protofind
