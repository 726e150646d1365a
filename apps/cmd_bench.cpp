// nlgeo bench sdf: run time of the signed-distance stage against a bare OpenVDB meshToVolume
// call on the same mesh, voxel and band (measured in the same run), and the exact backend's
// query rate. Figures are ratios and rates, not pass/fail thresholds.
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include "apps/commands.hpp"
#include "geometry/atomic_file.hpp"
#include "geometry/distance_band.hpp"
#include "geometry/errors.hpp"
#include "geometry/exact_distance.hpp"
#include "geometry/mesh_check.hpp"
#include "geometry/mesh_io.hpp"
#include "geometry/vdb_band.hpp"

#ifndef NLGEO_DATA_DIR
#define NLGEO_DATA_DIR "data"
#endif

namespace nlgeo::app {
namespace {

using Clock = std::chrono::steady_clock;

template <typename F>
double best_of(int repeat, F&& f) {
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

struct BenchArgs {
  std::string suite = "sdf";
  std::string data = std::string(NLGEO_DATA_DIR) + "/meshes";
  std::vector<int> resolutions{64, 128, 256};
  int repeat = 3;
  std::string out;
  int threads = 0;
};

int bench_sdf(const BenchArgs& args) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(args.data)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".STL") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError("no meshes found in '" + args.data + "'; pass --data DIR");

  std::ostringstream csv;
  csv << "mesh,triangles,closed,voxels_across,voxel,active_voxels,bare_meshToVolume_s,nlgeo_vdb_s,nlgeo_exact_s,"
         "ratio_vdb,ratio_exact,exact_query_points_per_s,exact_unsigned_points_per_s\n";
  std::printf("%-24s %8s %6s %5s %10s %9s %9s %9s %7s %7s %11s %11s\n", "mesh", "tris", "closed", "N", "active", "bare[s]",
              "vdb[s]", "exact[s]", "vdb/b", "exact/b", "query[pt/s]", "dist[pt/s]");
  for (const auto& file : files) {
    TriangleMesh mesh;
    try {
      mesh = load_mesh(file);
    } catch (const Error& e) {
      std::printf("%-24s skipped: %s\n", file.filename().string().c_str(), e.what());
      continue;
    }
    MeshCheckOptions quick;
    quick.self_intersections = false;
    const MeshReport report = check_mesh(mesh, quick);
    if (!report.usable_for_signed_distance) {
      std::printf("%-24s skipped: %s\n", file.filename().string().c_str(), report.unusable_reason.c_str());
      continue;
    }
    const bool closed = is_closed_and_oriented(mesh);
    const ExactDistance exact(mesh);
    const double extent = bounding_box(mesh).max_extent();
    for (int n : args.resolutions) {
      const double h = extent / n;
      const double half_width = 5.0 * h;  // the sdf default: 3h layer + 2h margin
      const double vdb_voxels = std::ceil(half_width / h) + 1.0;
      BareVdbTiming bare{};
      const double t_bare = best_of(args.repeat, [&] { bare = time_bare_mesh_to_volume(mesh, h, vdb_voxels); });
      DistanceBand band;
      const double t_vdb = best_of(args.repeat, [&] {
        // The same product as the bare call: signed values on the band (plus nlgeo's sparse index).
        band = build_distance_band(mesh, {.voxel = h, .half_width = half_width, .backend = DistanceBackend::vdb,
                                          .sign = SignSource::automatic, .closest_points = false}, &exact);
      });
      // The default pipeline: exact values, exact sign, normals, closest points and triangles.
      const double t_exact = best_of(args.repeat, [&] {
        band = build_distance_band(mesh, {.voxel = h, .half_width = half_width, .backend = DistanceBackend::exact,
                                          .sign = SignSource::automatic, .closest_points = true}, &exact);
      });
      // Query rate on random points of the band's box (coherence-free: the hard case).
      std::mt19937_64 rng(7);
      const BoundingBox box = bounding_box(mesh);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      std::vector<Vec3> points(20000);
      for (Vec3& p : points)
        for (int k = 0; k < 3; ++k) p[static_cast<std::size_t>(k)] = box.min[static_cast<std::size_t>(k)] + u(rng) * (box.max[static_cast<std::size_t>(k)] - box.min[static_cast<std::size_t>(k)]);
      double sink = 0.0;
      const double t_query = best_of(1, [&] { for (const Vec3& p : points) sink += exact.query(p).s; });
      const double t_dist = best_of(1, [&] { for (const Vec3& p : points) sink += exact.unsigned_distance(p, nullptr, nullptr); });
      const double rate_query = static_cast<double>(points.size()) / t_query;
      const double rate_dist = static_cast<double>(points.size()) / t_dist;
      std::printf("%-24s %8zu %6s %5d %10zu %9.4f %9.4f %9.4f %7.2f %7.2f %11.3g %11.3g%s\n", file.filename().string().c_str(),
                  mesh.triangles.size(), closed ? "yes" : "no", n, band.active.size(), t_bare, t_vdb, t_exact, t_vdb / t_bare,
                  t_exact / t_bare, rate_query, rate_dist, sink == 12345.678 ? " " : "");
      csv << file.filename().string() << ',' << mesh.triangles.size() << ',' << (closed ? 1 : 0) << ',' << n << ',' << h << ','
          << band.active.size() << ',' << t_bare << ',' << t_vdb << ',' << t_exact << ',' << t_vdb / t_bare << ','
          << t_exact / t_bare << ',' << rate_query << ',' << rate_dist << '\n';
      std::fflush(stdout);
    }
  }
  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    AtomicFile file(std::filesystem::path(args.out) / "bench_sdf.csv");
    file.stream() << csv.str();
    file.commit();
  }
  return 0;
}

}  // namespace

Command register_bench(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "benchmarks: run time against a baseline measured in the same run");
  cmd->add_option("SUITE", args->suite, "benchmark suite (sdf)")->check(CLI::IsMember({"sdf"}))->capture_default_str();
  cmd->add_option("--data", args->data, "directory of meshes to benchmark")->capture_default_str();
  cmd->add_option("--resolutions", args->resolutions, "voxels across the largest extent")->delimiter(',')->capture_default_str();
  cmd->add_option("--repeat", args->repeat, "repetitions per timing (best is kept)")->capture_default_str();
  cmd->add_option("--out", args->out, "directory for bench_sdf.csv");
  cmd->add_option("--threads", args->threads, "worker threads (default: all cores)");
  return [args] {
    std::unique_ptr<tbb::global_control> threads;
    if (args->threads > 0)
      threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      static_cast<std::size_t>(args->threads));
    return bench_sdf(*args);
  };
}

}  // namespace nlgeo::app
