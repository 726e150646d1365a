// Options shared by the commands that read a mesh.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include <nlgeo/geometry/mesh_io.hpp>

namespace nlgeo::app {

struct MeshArgs {
  std::string path;
  double scale = 1.0;
  std::vector<double> translate{0.0, 0.0, 0.0};
  /// The loader options these arguments describe.
  MeshLoadOptions load_options() const { return {.scale = scale, .translate = {translate[0], translate[1], translate[2]}, .weld = true}; }
};

inline void add_mesh_options(CLI::App& cmd, MeshArgs& args) {
  cmd.add_option("MESH", args.path, "surface mesh: STL (ASCII or binary), OBJ, PLY or OFF")->required();
  cmd.add_option("--scale", args.scale, "multiply file coordinates by this (e.g. 0.001 for mm -> m)")->capture_default_str();
  cmd.add_option("--translate", args.translate, "add this vector after scaling, world units")->expected(3)->capture_default_str();
}

}  // namespace nlgeo::app
