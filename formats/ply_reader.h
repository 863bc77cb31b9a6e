#pragma once
// A PLY reader of our own (ASCII, binary little- and big-endian): vertices x, y, z and face
// index lists, any other element or property skipped by its declared type. Assimp 5.2's binary
// PLY reader can crash on sound files (seen on our own morphs), so PLY never goes through it.
// Every count is checked against the bytes present before anything is allocated.
#include <string>

#include "common/mesh.h"

namespace protofind {

// InputError naming `name` and the problem (header line, element, truncation).
Mesh ReadPly(const std::string& bytes, const std::string& name);

}  // namespace protofind
