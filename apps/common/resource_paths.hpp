// Where the command finds what it ships with: the bundled meshes and scenes (data/) and the helper
// scripts (scripts/). An installed nlgeo finds them relative to its own location, in
// PREFIX/share/nlgeo; a binary in the build tree, which has no share/ beside it, uses the source tree
// it was built from.
#pragma once

#include <filesystem>

namespace nlgeo::app {

/// The folder holding meshes/ and scenes/: PREFIX/share/nlgeo/data next to an installed binary,
/// else the source tree's data/.
std::filesystem::path data_dir();

/// The folder holding the helper scripts (plot_accuracy.py, peer_fem.py): PREFIX/share/nlgeo/scripts
/// next to an installed binary, else the source tree's scripts/.
std::filesystem::path scripts_dir();

}  // namespace nlgeo::app
