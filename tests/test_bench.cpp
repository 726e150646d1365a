// The benchmarks' reduced runs, so that they cannot rot: `nlgeo bench accuracy --quick` on a few
// cases and methods (each run a real `nlgeo solve` process), checked for complete tables, the
// order of convergence theory gives, exact flux conservation and the plot; `nlgeo bench stress
// --quick`, every family, each row passing the check theory gives it.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_support.hpp"

namespace {

using nlgeo_test::run_nlgeo;
using nlgeo_test::TempDir;
namespace fs = std::filesystem;

std::vector<std::map<std::string, std::string>> read_csv(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::map<std::string, std::string> row;
    for (const std::string& h : header) std::getline(ls, row[h], ',');
    rows.push_back(row);
  }
  return rows;
}

TEST(BenchAccuracy, QuickRunGivesCompleteTablesSecondOrderAndThePlot) {
  const TempDir dir("bench-accuracy");
  const fs::path out = dir.path() / "out";
  const auto r = run_nlgeo(dir.path(), {"bench", "accuracy", "--quick", "--cases", "ball,interval", "--methods",
                                        "vc-local,vc-local-plain-layer,sph", "--out", out.string(), "--threads", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto rows = read_csv(out / "accuracy.csv");
  ASSERT_EQ(rows.size(), 2U * 3U * 2U) << "2 cases x 3 methods x 2 h";
  std::map<std::string, std::vector<double>> error;
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("ok"), "1") << row.at("case") << " " << row.at("method") << ": " << row.at("message");
    EXPECT_GT(std::stod(row.at("points")), 0.0);
    EXPECT_GT(std::stod(row.at("peak_rss_kb")), 0.0);
    EXPECT_GE(std::stod(row.at("wall_seconds")), std::stod(row.at("compute_seconds")));
    error[row.at("case") + " " + row.at("method")].push_back(std::stod(row.at("l2_relative")));
    // The computed flux is −Σ V f to round-off (steady balance); against ∫_Γ ∇u*·n it is off by the
    // source's quadrature: second order, below 1e-3 of the flux scale on these grids.
    EXPECT_LT(std::stod(row.at("flux_error")), 1e-3) << row.at("case") << " " << row.at("method");
  }
  // The default treatment is second order: h = 1/16 → 1/24 on the ball, 1/64 → 1/128 on the interval.
  const double ball_order = std::log(error["ball vc-local"][0] / error["ball vc-local"][1]) / std::log(1.5);
  const double interval_order = std::log(error["interval vc-local"][0] / error["interval vc-local"][1]) / std::log(2.0);
  EXPECT_GT(ball_order, 1.7) << error["ball vc-local"][0] << " → " << error["ball vc-local"][1];
  EXPECT_GT(interval_order, 1.7) << error["interval vc-local"][0] << " → " << error["interval vc-local"][1];
  // Every sweep has a wall and a compute row of times to each target error.
  const auto times = read_csv(out / "time_to_error.csv");
  EXPECT_EQ(times.size(), 2U * 6U);
  std::ifstream js(out / "accuracy.json");
  const nlohmann::json records = nlohmann::json::parse(js);
  ASSERT_EQ(records.size(), rows.size());
  EXPECT_TRUE(records[0].contains("stages"));
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0) {
    std::ifstream png(out / "accuracy.png", std::ios::binary);
    char magic[4] = {};
    png.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << "accuracy.png missing or not a PNG";
  }
}

TEST(BenchAccuracy, UnknownCaseIsRefusedWithTheValidOnes) {
  const TempDir dir("bench-accuracy-bad");
  const auto r = run_nlgeo(dir.path(), {"bench", "accuracy", "--cases", "sphere"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ball"), std::string::npos) << r.err;
}

TEST(BenchStress, QuickRunPassesEveryCaseOfEveryFamily) {
  const TempDir dir("bench-stress");
  const fs::path out = dir.path() / "out";
  const auto r = run_nlgeo(dir.path(), {"bench", "stress", "--quick", "--out", out.string(), "--timeout", "120"});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  std::ifstream js(out / "stress.json");
  const nlohmann::json rows = nlohmann::json::parse(js);
  std::map<std::string, int> per_family;
  std::map<std::string, nlohmann::json> by_case;
  for (const auto& row : rows) {
    ++per_family[row["family"].get<std::string>()];
    by_case[row["case"].get<std::string>()] = row;
    EXPECT_TRUE(row["pass"].get<bool>()) << row.dump();
    for (const char* key : {"value", "bound", "relative_l2", "seconds"}) EXPECT_TRUE(row[key].is_number()) << key << ": " << row.dump();
  }
  for (const char* family : {"explicit-dt", "long-run", "horizon", "epsilon", "kernels", "contrast", "geometry", "neumann", "condition"})
    EXPECT_GE(per_family[family], 1) << family;
  // The figures docs/results.md quotes, at the coarse end: the Lanczos limit within 5% of 2/λ_max
  // (never above), Gershgorin's well below; mass to round-off over 10⁴ steps; a gap narrower
  // than δ is found and warned about.
  EXPECT_LE(by_case["Lanczos limit / (2/lambda_max)"]["value"].get<double>(), 1.0);
  EXPECT_GE(by_case["Lanczos limit / (2/lambda_max)"]["value"].get<double>(), 0.95);
  EXPECT_LT(by_case["Gershgorin limit / (2/lambda_max)"]["value"].get<double>(), 0.8);
  EXPECT_LT(by_case["10000 explicit steps, insulated"]["value"].get<double>(), 1e-12);
  EXPECT_NE(by_case["balls 0.05 apart, delta = 0.12"]["outcome"].get<std::string>().find("warned"), std::string::npos);
  const auto csv = read_csv(out / "stress.csv");
  EXPECT_EQ(csv.size(), rows.size());
}

TEST(BenchStress, UnknownFamilyIsRefused) {
  const TempDir dir("bench-stress-bad");
  const auto r = run_nlgeo(dir.path(), {"bench", "stress", "--families", "wobble"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("explicit-dt"), std::string::npos) << r.err;
}

}  // namespace
