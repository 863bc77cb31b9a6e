#pragma once
// How to load a listed model: the unit and up axis its source stated, "auto" where it stated
// none. Kept apart from fetch.h so that headers of the HTTP code need not see Eigen.
#include <nlohmann/json.hpp>

#include "formats/mesh_io.h"
#include "offline/sources/model_source.h"

namespace protofind {

MeshLoadOptions RecordLoadOptions(const ModelRecord& record);
// The same from a manifest or selection entry ("units", "up_axis").
MeshLoadOptions ManifestLoadOptions(const nlohmann::json& entry);

}  // namespace protofind
