#pragma once
// Mesh files in and out. Loading goes through assimp (OBJ, PLY, STL, OFF, glTF 2.0/GLB, COLLADA,
// FBX, 3DS and whatever else it reads) into one canonical mesh: node transforms applied, Z up,
// metres. The assimp headers stay inside mesh_io.cpp, and this library is linked by the offline
// side only.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace protofind {

struct MeshLoadOptions {
  // Length unit of the file's coordinates. "auto": what the file states (glTF is metres, COLLADA
  // has <unit>, FBX a unit scale factor), metres where it states nothing. Otherwise one of
  // m, cm, mm, in, ft, or a positive number of metres per file unit; this overrides the file.
  std::string units = "auto";
  // Which file axis points up. "auto": what the file states (glTF is +y, COLLADA <up_axis>, FBX
  // UpAxis), +z where it states nothing. Otherwise one of +x, -x, +y, -y, +z, -z.
  std::string up_axis = "auto";
  // Shift the mesh along z so that its lowest point lies on the plane z = 0.
  bool rest_on_plane = true;
  // Files larger than this are refused before they are parsed (bytes).
  std::uint64_t max_file_bytes = 512ull << 20;
  // Meshes with more triangles than this are refused.
  std::size_t max_triangles = 4'000'000;

  void Check() const;  // UsageError naming the field
};

// What loading did to the file's data, recorded beside every model.
struct MeshLoadReport {
  std::string file;
  std::string format;            // file extension, lower case
  double metres_per_unit = 1.0;  // scale applied
  std::string units_from;        // "file", "option" or "default"
  std::string up_axis;           // the file axis that became +z
  std::string up_axis_from;      // "file", "option" or "default"
  double z_shift_m = 0.0;        // translation along z applied by rest_on_plane
  std::size_t input_meshes = 0;  // meshes in the file's scene
  std::size_t triangles = 0;
  std::size_t vertices = 0;
  std::vector<std::string> warnings;

  nlohmann::json ToJson() const;
};

struct LoadedMesh {
  Mesh mesh;
  MeshLoadReport report;
};

// Throws InputError naming the file on a missing, oversized, unreadable or unusable mesh.
LoadedMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

// Lists the extensions (lower case, with dot) the loader accepts.
bool IsMeshFileExtension(const std::string& extension);

// How a mesh is written: the file's own conventions are applied on the way out, so that loading
// the file with "auto" units and axis gives back the canonical mesh.
struct MeshWriteOptions {
  // Metres per file unit written into the coordinates. For formats that state their unit
  // (COLLADA, FBX) the statement matches; glTF is always metres.
  double metres_per_unit = 1.0;
  // The file axis that carries the canonical +z ("+z" or "+y"). glTF is always +y.
  std::string up_axis = "+z";
};

// Writes by extension: .obj .ply .stl .off (own writers), .glb .gltf .dae .fbx (assimp). The
// file appears under its name only when complete. OutputError naming the path on failure.
void WriteMesh(const std::filesystem::path& path, const Mesh& mesh,
               const MeshWriteOptions& options = {});

}  // namespace protofind
