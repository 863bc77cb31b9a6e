#pragma once
// Procedural kitchen objects (the classes a query asks for) and the things an internet search
// returns with them: another meaning of the word, whole scenes holding the object, and similar
// objects. Every builder takes a generator and a detail level, so that shapes and face counts
// vary as uploaded models do.
#include <string>
#include <vector>

#include "common/mesh.h"
#include "common/random.h"

namespace protofind::kitchen {

// The object classes of the generated database (canonical labels).
const std::vector<std::string>& ObjectClasses();
// Shapes that are not kitchen objects: trophies, busts, flower pots, scenes, ...
const std::vector<std::string>& OtherShapes();

// Builds one instance. `detail` in [0, 7] sets the tessellation (0: a few dozen faces, 7: a
// few thousand). Throws std::invalid_argument on an unknown kind.
Mesh Build(const std::string& kind, Rng& rng, int detail);

}  // namespace protofind::kitchen
