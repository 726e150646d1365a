// JSON views of library results, and atomic JSON file output.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_preparation.hpp>

namespace nlgeo::app {

nlohmann::json to_json(const BoundingBox& box);
nlohmann::json to_json(const MeshReport& report);
nlohmann::json to_json(const AreaIdentity& identity);
nlohmann::json to_json(const MeshPreparationLog& log);
nlohmann::json to_json(const HoleReport& hole);
nlohmann::json to_json(const std::vector<HoleReport>& holes);
nlohmann::json to_json(const std::vector<StageTime>& stages);

/// Writes `value` (indented) to a temporary sibling and renames it onto `path`.
/// @throw OutputError when it cannot be written.
void write_json_file(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace nlgeo::app
