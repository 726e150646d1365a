// The bundled scenes' numbers, pinned: each scene (at a coarse h, so that the suite stays fast)
// is solved in-process and its report's errors, fluxes, balance, layer sum, point and iteration
// counts are compared with tests/data/pinned/SCENE.json, recorded before the pipeline was
// restructured. A refactor that changes behaviour fails here; a change meant to move a number
// re-records the file (NLGEO_UPDATE_PINNED=1 build/tests/test_pinned_reports) and says why in
// its commit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/common/scene.hpp"
#include "apps/common/solve_job.hpp"
#include "apps/common/terminal_progress.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct PinnedScene {
  std::string name;
  std::vector<std::string> overrides;
};

// Coarse versions of every bundled scene except the plate (its thin wall needs ~10^5 points at
// any admissible h; e2e_solve runs it).
const std::vector<PinnedScene> kScenes = {
    {"manufactured_torus", {"discretization.h=0.08"}},     {"transient_torus", {"discretization.h=0.08"}},
    {"dirty_sphere_with_hole", {"discretization.h=0.12"}}, {"paper_example3", {"discretization.h=0.025"}},
    {"spot_cooling", {"discretization.h=0.06"}},
};

// The report's numbers a user reads; timings, paths and versions are left out.
json pinned_part(const json& report) {
  json out;
  for (const char* key : {"errors", "flux", "balance", "layer_sum", "mass", "points", "neumann_c", "regions", "surface"})
    if (report.contains(key)) out[key] = report[key];
  // The balance's net and relative parts are round-off (sources + fluxes); both terms are kept.
  if (out.contains("balance")) {
    out["balance"].erase("net");
    out["balance"].erase("relative");
  }
  if (report.contains("solver")) {
    json solver = report["solver"];
    for (const char* noisy : {"seconds", "seconds_per_iteration"}) solver.erase(noisy);
    out["solver"] = solver;
  }
  return out;
}

// Numbers equal to 1e-12 relative (bit for bit in practice; the slack absorbs the sanitizer
// build's -O1 should it ever round differently), everything else equal.
void expect_same(const json& pinned, const json& now, const std::string& where) {
  if (pinned.is_number_float() || now.is_number_float()) {
    ASSERT_TRUE(now.is_number()) << where << ": " << now.dump();
    const double a = pinned.get<double>(), b = now.get<double>();
    EXPECT_LE(std::abs(a - b), 1e-12 * std::max(std::abs(a), std::abs(b)) + 1e-300) << where << ": pinned " << a << ", now " << b;
  } else if (pinned.is_object()) {
    ASSERT_TRUE(now.is_object()) << where;
    for (const auto& [key, value] : pinned.items()) {
      ASSERT_TRUE(now.contains(key)) << where << "." << key << " is gone";
      expect_same(value, now[key], where + "." + key);
    }
    for (const auto& [key, value] : now.items()) EXPECT_TRUE(pinned.contains(key)) << where << "." << key << " is new";
  } else if (pinned.is_array()) {
    ASSERT_TRUE(now.is_array() && now.size() == pinned.size()) << where;
    for (std::size_t i = 0; i < pinned.size(); ++i) expect_same(pinned[i], now[i], where + "[" + std::to_string(i) + "]");
  } else {
    EXPECT_EQ(pinned, now) << where;
  }
}

class PinnedReport : public ::testing::TestWithParam<PinnedScene> {};

TEST_P(PinnedReport, IsUnchanged) {
  const PinnedScene& scene = GetParam();
  const fs::path source(NLGEO_SOURCE_DIR);
  const nlgeo_test::TempDir dir("pinned-" + scene.name);
  std::ostringstream log;
  nlgeo::app::Progress progress(nlgeo::app::ProgressMode::quiet, log);
  const nlgeo::app::Scene parsed = nlgeo::app::load_scene(source / "data/scenes" / (scene.name + ".toml"), scene.overrides);
  const json now = pinned_part(nlgeo::app::run_solve(parsed, dir.path() / "out", progress).report);
  const fs::path file = source / "tests/data/pinned" / (scene.name + ".json");
  if (std::getenv("NLGEO_UPDATE_PINNED") != nullptr) {
    std::ofstream(file) << now.dump(1) << '\n';  // re-record, then compare with what was written
  }
  std::ifstream in(file);
  ASSERT_TRUE(in) << file << " is missing: record it with NLGEO_UPDATE_PINNED=1";
  expect_same(json::parse(in), now, scene.name);
}

std::string scene_name(const ::testing::TestParamInfo<PinnedScene>& param) { return param.param.name; }

INSTANTIATE_TEST_SUITE_P(BundledScenes, PinnedReport, ::testing::ValuesIn(kScenes), scene_name);

}  // namespace
