// nlgeo bench sdf: run time of the signed-distance stage against a bare OpenVDB meshToVolume
// call on the same mesh, voxel and band (measured in the same run), and the exact backend's
// query rate.
// nlgeo bench operator: the nonlocal operator on a 3D ball, assembled (CSR sparse product, its
// effective bandwidth against a streaming probe run in the same process) against matrix-free
// (run tables), with table-build and assembly rates and bytes per point of each form.
// Figures are ratios and rates, not pass/fail thresholds.
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/vdb_band.hpp>
#include <nlgeo/nonlocal/bandwidth_probe.hpp>
#include <nlgeo/nonlocal/kernels.hpp>
#include <nlgeo/nonlocal/stencil_operator.hpp>

#include "apps/bench/bench_accuracy.hpp"
#include "apps/bench/bench_solve.hpp"
#include "apps/bench/bench_stress.hpp"
#include "apps/cli/commands.hpp"
#include "apps/common/resource_paths.hpp"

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
  std::string data = (data_dir() / "meshes").string();
  std::vector<int> resolutions{64, 128, 256};
  int repeat = 3;
  std::string out;
  int threads = 0;
  // operator suite
  std::int64_t points = 1000000;
  std::string kernel = "quintic";
  double delta_over_h = 3.0;
  // solve suite: the preconditioner comparison instead of the Jacobi tables
  bool amg = false;
  std::vector<int> amg_inverse_spacings{16, 32, 48};
  // accuracy suite
  AccuracyBenchOptions accuracy;
  // stress suite
  StressOptions stress;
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
  std::printf("%-24s %8s %6s %5s %10s %9s %9s %9s %7s %7s %11s %11s\n", "mesh", "tris", "closed", "N", "active", "bare[s]", "vdb[s]",
              "exact[s]", "vdb/b", "exact/b", "query[pt/s]", "dist[pt/s]");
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
        band = build_distance_band(
            mesh,
            {.voxel = h, .half_width = half_width, .backend = DistanceBackend::vdb, .sign = SignSource::automatic, .closest_points = false},
            &exact);
      });
      // The default pipeline: exact values, exact sign, normals, closest points and triangles.
      const double t_exact = best_of(args.repeat, [&] {
        band = build_distance_band(mesh,
                                   {.voxel = h,
                                    .half_width = half_width,
                                    .backend = DistanceBackend::exact,
                                    .sign = SignSource::automatic,
                                    .closest_points = true},
                                   &exact);
      });
      // Query rate on random points of the band's box (coherence-free: the hard case).
      std::mt19937_64 rng(7);
      const BoundingBox box = bounding_box(mesh);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      std::vector<Vec3> points(20000);
      for (Vec3& p : points)
        for (int k = 0; k < 3; ++k)
          p[static_cast<std::size_t>(k)] =
              box.min[static_cast<std::size_t>(k)] + u(rng) * (box.max[static_cast<std::size_t>(k)] - box.min[static_cast<std::size_t>(k)]);
      double sink = 0.0;
      const double t_query = best_of(1, [&] {
        for (const Vec3& p : points) sink += exact.query(p).s;
      });
      const double t_dist = best_of(1, [&] {
        for (const Vec3& p : points) sink += exact.unsigned_distance(p, nullptr, nullptr);
      });
      const double rate_query = static_cast<double>(points.size()) / t_query;
      const double rate_dist = static_cast<double>(points.size()) / t_dist;
      std::printf("%-24s %8zu %6s %5d %10zu %9.4f %9.4f %9.4f %7.2f %7.2f %11.3g %11.3g%s\n", file.filename().string().c_str(),
                  mesh.triangles.size(), closed ? "yes" : "no", n, band.active.size(), t_bare, t_vdb, t_exact, t_vdb / t_bare,
                  t_exact / t_bare, rate_query, rate_dist, sink == 12345.678 ? " " : "");
      csv << file.filename().string() << ',' << mesh.triangles.size() << ',' << (closed ? 1 : 0) << ',' << n << ',' << h << ','
          << band.active.size() << ',' << t_bare << ',' << t_vdb << ',' << t_exact << ',' << t_vdb / t_bare << ',' << t_exact / t_bare
          << ',' << rate_query << ',' << rate_dist << '\n';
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

int bench_operator(const BenchArgs& args) {
  if (args.points < 1000) throw ParameterError("--points must be at least 1000, got " + std::to_string(args.points));
  if (!(args.delta_over_h >= 1.0)) throw ParameterError("--delta-over-h must be at least 1, got " + std::to_string(args.delta_over_h));
  if (args.repeat < 1) throw ParameterError("--repeat must be at least 1, got " + std::to_string(args.repeat));
  const int threads = tbb::this_task_arena::max_concurrency();
  const unsigned cores = std::thread::hardware_concurrency();

  // 1. Points: cell centres inside the ball |x| < 0.5, h from the ball's volume and --points.
  const double pi = 3.141592653589793, radius = 0.5;
  const double h = std::cbrt(4.0 / 3.0 * pi * radius * radius * radius / static_cast<double>(args.points));
  const int across = static_cast<int>(std::ceil(2.0 * radius / h)) + 2;
  UniformGrid grid;
  grid.dimension = 3;
  grid.spacing = h;
  grid.origin = {-radius - 0.5 * h, -radius - 0.5 * h, -radius - 0.5 * h};
  grid.dims = {across, across, across};
  const PointSet points = points_inside(grid, [radius](const Vec3& x) { return norm(x) - radius; });
  const std::size_t n = points.size();
  const double dn = static_cast<double>(n);

  // 2. Stencil (moment correction on) and the operator's run tables, timed.
  const Kernel kernel = make_kernel(args.kernel, 3);
  const Stencil stencil = build_stencil({.dimension = 3, .spacing = h, .horizon = args.delta_over_h * h, .moment_correction = true},
                                        [&kernel](double r) { return kernel.value(r); });
  std::printf(
      "nlgeo bench operator: 3D ball R = 0.5, %zu points, h = %.6g, delta = %g h, kernel %s, %zu neighbours per interior row, "
      "%d threads (%u cores), best of %d\n",
      n, h, args.delta_over_h, args.kernel.c_str(), stencil.offsets.size(), threads, cores, args.repeat);
  std::fflush(stdout);
  std::unique_ptr<StencilOperator> op;
  const double t_table = best_of(args.repeat, [&] {
    op.reset();
    op = std::make_unique<StencilOperator>(points, stencil);
  });

  // 3. Assembly straight from the run tables: the process's first (its pages are new to the
  // process; on a virtual machine the host may have to back them too), then into a fresh matrix
  // each time (allocation and the kernel's zero-filled pages included), then into the same
  // storage (StencilOperator::assemble(a) reuses it: the building of the rows alone).
  SparseRowMatrix a;
  auto t0 = Clock::now();
  op->assemble(a);
  const double t_assemble_first = std::chrono::duration<double>(Clock::now() - t0).count();
  double t_assemble_fresh = 1e300;
  for (int r = 0; r < args.repeat; ++r) {
    a = SparseRowMatrix();
    t0 = Clock::now();
    op->assemble(a);
    t_assemble_fresh = std::min(t_assemble_fresh, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  const double t_assemble_reuse = best_of(args.repeat, [&] { op->assemble(a); });
  const auto nnz = static_cast<double>(a.nonZeros());

  // 4. Interleaved rounds, best of each: the streaming probe (STREAM triad, 3 × 128 MiB), Eigen's
  // product (serial without OpenMP), the TBB row-parallel CSR product over Eigen's arrays, and the
  // matrix-free apply. Interleaving exposes all four to the same machine state.
  BandwidthProbe probe;
  probe.triad();  // warm-up
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u01(-1.0, 1.0);
  std::vector<double> u(n), y_csr, y_free;
  for (double& v : u) v = u01(rng);
  const Eigen::Map<const Eigen::VectorXd> uv(u.data(), static_cast<Eigen::Index>(n));
  Eigen::VectorXd y_eigen(static_cast<Eigen::Index>(n));
  double t_probe = 1e300, t_eigen = 1e300, t_csr = 1e300, t_free = 1e300;
  const int rounds = 5 * args.repeat;
  for (int r = 0; r < rounds; ++r) {
    t_probe = std::min(t_probe, probe.triad());
    t_eigen = std::min(t_eigen, best_of(1, [&] { y_eigen.noalias() = a * uv; }));
    t_csr = std::min(t_csr, best_of(1, [&] { multiply(a, u, y_csr); }));
    t_free = std::min(t_free, best_of(1, [&] { op->apply(u, y_free); }));
  }
  double worst = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    worst = std::max(worst, std::abs(y_free[i] - y_csr[i]));
    scale = std::max(scale, std::abs(y_csr[i]));
  }
  // Bytes a CSR product must move at least: values (8) and 64-bit column indices (8) per non-zero,
  // the row offsets (8 per row, + 1), x once (8 per point) and y once (8 per point).
  const double spmv_bytes = nnz * 16.0 + (dn + 1.0) * 8.0 + dn * 8.0 + dn * 8.0;
  const double probe_bw = static_cast<double>(probe.bytes_per_triad()) / t_probe;
  const double bw_eigen = spmv_bytes / t_eigen, bw_csr = spmv_bytes / t_csr;
  const double csr_bytes_per_point = (nnz * 16.0 + (dn + 1.0) * 8.0) / dn;
  const double free_bytes_per_point = static_cast<double>(op->storage_bytes()) / dn;
  const double difference = scale > 0.0 ? worst / scale : worst;

  // 5. The table (and the CSV).
  std::printf("%-54s %12s %-6s %s\n", "quantity", "value", "unit", "goal");
  auto row = [](const char* name, double value, const char* unit, const char* goal) {
    std::printf("%-54s %12.4g %-6s %s\n", name, value, unit, goal);
  };
  row("points", dn, "", "");
  row("interior rows (every stencil neighbour a point) / points", static_cast<double>(op->interior_rows()) / dn, "", "");
  row("runs", static_cast<double>(op->run_count()), "", "");
  row("non-zeros (assembled)", nnz, "", "");
  row("run tables: build time", t_table, "s", "");
  row("assembly, first in the process", t_assemble_first, "s", "");
  row("assembly into a fresh matrix", t_assemble_fresh, "s", "");
  row("assembly into the same storage", t_assemble_reuse, "s", "");
  row("assembly rate, fresh matrix", nnz / t_assemble_fresh, "nnz/s", ">= 1e8");
  row("assembly rate, same storage", nnz / t_assemble_reuse, "nnz/s", ">= 1e8");
  row("streaming probe (triad, STREAM bytes)", probe_bw / 1e9, "GB/s", "");
  row("SpMV Eigen (serial): time", t_eigen, "s", "");
  row("SpMV Eigen (serial): effective bandwidth / probe", bw_eigen / probe_bw, "", "");
  row("SpMV TBB row-parallel: time", t_csr, "s", "");
  row("SpMV TBB row-parallel: effective bandwidth", bw_csr / 1e9, "GB/s", "");
  row("SpMV TBB row-parallel: effective bandwidth / probe", bw_csr / probe_bw, "", ">= 0.7");
  row("matrix-free apply: time", t_free, "s", "");
  row("speed-up matrix-free / TBB SpMV", t_csr / t_free, "x", ">= 3");
  row("speed-up matrix-free / Eigen SpMV", t_eigen / t_free, "x", "");
  row("bytes/point, CSR (values, indices, offsets)", csr_bytes_per_point, "B", "");
  row("bytes/point, matrix-free (storage_bytes / points)", free_bytes_per_point, "B", "<= 100");
  row("max |apply - A u| / max |A u|", difference, "", "round-off");
  std::fflush(stdout);

  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    AtomicFile file(std::filesystem::path(args.out) / "bench_operator.csv");
    file.stream() << "points,h,delta_over_h,kernel,threads,cores,neighbours_per_row,interior_rows,runs,nnz,table_s,assemble_first_s,"
                     "assemble_fresh_s,assemble_reuse_s,probe_bytes_per_s,spmv_bytes,spmv_eigen_s,spmv_tbb_s,spmv_eigen_bw_over_probe,"
                     "spmv_tbb_bw_over_probe,apply_s,speedup_vs_tbb,speedup_vs_eigen,csr_bytes_per_point,free_bytes_per_point,"
                     "relative_difference\n"
                  << n << ',' << h << ',' << args.delta_over_h << ',' << args.kernel << ',' << threads << ',' << cores << ','
                  << stencil.offsets.size() << ',' << op->interior_rows() << ',' << op->run_count() << ',' << a.nonZeros() << ',' << t_table
                  << ',' << t_assemble_first << ',' << t_assemble_fresh << ',' << t_assemble_reuse << ',' << probe_bw << ',' << spmv_bytes
                  << ',' << t_eigen << ',' << t_csr << ',' << bw_eigen / probe_bw << ',' << bw_csr / probe_bw << ',' << t_free << ','
                  << t_csr / t_free << ',' << t_eigen / t_free << ',' << csr_bytes_per_point << ',' << free_bytes_per_point << ','
                  << difference << '\n';
    file.commit();
  }
  return 0;
}

}  // namespace

Command register_bench(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "benchmarks: run time against a baseline measured in the same run");
  cmd->add_option("SUITE", args->suite,
                  "benchmark suite: sdf (signed distance vs OpenVDB), operator (nonlocal operator, "
                  "matrix-free vs assembled), solve (CG iterations, a 1e6-point steady solve), accuracy (run time against "
                  "error for every formulation, with a finite-element peer) or stress (numerical stability, one row per case)")
      ->check(CLI::IsMember({"sdf", "operator", "solve", "accuracy", "stress"}))
      ->capture_default_str();
  cmd->add_option("--data", args->data, "sdf: directory of meshes to benchmark")->capture_default_str();
  cmd->add_option("--resolutions", args->resolutions, "sdf: voxels across the largest extent")->delimiter(',')->capture_default_str();
  cmd->add_option("--repeat", args->repeat, "repetitions per timing, best kept (operator: 5x as many interleaved rounds of the products)")
      ->capture_default_str();
  cmd->add_option("--points", args->points, "operator, solve: grid points inside the ball of radius 0.5 (sets h)")->capture_default_str();
  cmd->add_flag("--amg", args->amg,
                "solve: compare multigrid with BoomerAMG (amg, amg-surrogate; builds with PETSc) instead of the Jacobi tables; "
                "--points 0 skips the large ball");
  cmd->add_option("--amg-inverse-h", args->amg_inverse_spacings, "solve --amg: the spacings h = 1/N of the table")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--kernel", args->kernel, "operator: interaction kernel (constant, linear, gaussian, quintic, sign-changing)")
      ->capture_default_str();
  cmd->add_option("--delta-over-h", args->delta_over_h, "operator: horizon delta in grid spacings")->capture_default_str();
  cmd->add_option("--out", args->out,
                  "directory for bench_sdf.csv, bench_operator.csv or bench_solve.csv; accuracy: for its CSV, JSON and plots (default "
                  "bench-accuracy); stress: for stress.csv and stress.json (default bench-stress)");
  cmd->add_option("--threads", args->threads, "worker threads (default: all cores)");
  AccuracyBenchOptions& acc = args->accuracy;
  cmd->add_option("--cases", acc.cases, "accuracy: cases (default all)")->delimiter(',')->check(CLI::IsMember(accuracy_cases()));
  cmd->add_option("--methods", acc.methods, "accuracy: methods (default all)")->delimiter(',')->check(CLI::IsMember(accuracy_methods()));
  cmd->add_flag("--quick", acc.quick, "accuracy: the coarse end only (two h per case, delta = 3h); stress: a few cases per family");
  cmd->add_option("--families", args->stress.families, "stress: families (default all)")
      ->delimiter(',')
      ->check(CLI::IsMember(stress_families()));
  cmd->add_flag("--peer", acc.peer, "accuracy: also the finite-element peer (gmsh + DOLFINx; scripts/setup.sh peer installs it)");
  cmd->add_option("--scaling-points", acc.scaling_points, "accuracy: time per point against points on the ball up to this many (0: skip)")
      ->capture_default_str();
  cmd->add_option("--timeout", acc.timeout_seconds, "accuracy, stress: seconds after which a run (a case) is stopped")
      ->capture_default_str();
  return [args] {
    std::unique_ptr<tbb::global_control> threads;
    if (args->threads > 0)
      threads =
          std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(args->threads));
    if (args->suite == "accuracy") {
      AccuracyBenchOptions o = args->accuracy;
      o.threads = args->threads;
      if (!args->out.empty()) o.out = args->out;
      return bench_accuracy(o);
    }
    if (args->suite == "stress") {
      StressOptions o = args->stress;
      o.quick = args->accuracy.quick;
      o.timeout_seconds = args->accuracy.timeout_seconds;
      if (!args->out.empty()) o.out = args->out;
      return bench_stress(o);
    }
    if (args->suite == "solve" && !args->out.empty()) std::filesystem::create_directories(args->out);
    if (args->suite == "solve" && args->amg)
      return bench_solve_amg(static_cast<double>(args->points), args->amg_inverse_spacings,
                             args->out.empty() ? std::string() : (std::filesystem::path(args->out) / "bench_solve_amg.csv").string());
    if (args->suite == "solve")
      return bench_solve(static_cast<double>(args->points),
                         args->out.empty() ? std::string() : (std::filesystem::path(args->out) / "bench_solve.csv").string());
    return args->suite == "operator" ? bench_operator(*args) : bench_sdf(*args);
  };
}

}  // namespace nlgeo::app
