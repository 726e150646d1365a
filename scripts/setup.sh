#!/usr/bin/env bash
# One-step set-up for nlgeo on Debian 12 (run as root, or with sudo available):
#   scripts/setup.sh run        install what is missing, build (Release), run the default job
#   scripts/setup.sh test       install what is missing, build (Release, -Werror) with the API reference
#                               (Doxygen, warnings as errors), run all tests
#   scripts/setup.sh sanitize   the same tests under AddressSanitizer + UBSan (Debug-ish, -O1)
#   scripts/setup.sh format     check that every C++ source is as the committed .clang-format lays it out
#   scripts/setup.sh peer       also install the finite-element peer of `nlgeo bench accuracy --peer` (gmsh +
#                               DOLFINx 0.5 with PETSc/hypre: 195 packages, 847 MB, about 2 minutes), build, and
#                               run the peer once on the ball (which fills its JIT cache)
#   scripts/setup.sh fuzz       build the libFuzzer targets with clang-14 (ASan + UBSan) in build-fuzz/ and
#                               run each for NLGEO_FUZZ_SECONDS (default 60); fails on any finding
# Idempotent: packages already installed are not touched, builds are incremental.
set -euo pipefail
mode="${1:-run}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

packages=(cmake g++ make libcgal-dev libgmp-dev libmpfr-dev libopenvdb-dev libboost-iostreams-dev libtbb-dev
          libeigen3-dev libassimp-dev libgtest-dev libgmock-dev libmuparser-dev libtomlplusplus-dev libcli11-dev
          nlohmann-json3-dev python3-vtk9 python3-numpy python3-matplotlib
          python3-dev python3-pybind11 pybind11-dev python3-pytest doxygen
          libpetsc-real-dev libopenmpi-dev openmpi-bin)  # MPI runs and BoomerAMG: 114 more packages, 94 MB download, 413 MB
if [ "$mode" = fuzz ]; then packages+=(clang-14 libclang-rt-14-dev); fi
if [ "$mode" = format ]; then packages=(clang-format); fi
if [ "$mode" = peer ]; then packages+=(python3-dolfinx gmsh python3-gmsh); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

jobs="$(nproc)"
case "$mode" in
  run)
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DNLGEO_BUILD_TESTS=OFF >/dev/null
    cmake --build build --target nlgeo -j "$jobs"
    ./build/apps/nlgeo solve data/scenes/spot_cooling.toml --out out/spot_cooling
    echo "setup: open out/spot_cooling/solution.vti in ParaView (arrays solution, layer, sdf; Slice it, or Contour sdf = 0 for the surface);"
    echo "       out/spot_cooling/report.json has the stages, the solver report and the heat balance"
    ;;
  test)
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DNLGEO_WERROR=ON -DNLGEO_BUILD_TESTS=ON >/dev/null
    cmake --build build -j "$jobs"
    cmake --build build --target docs  # build/docs/html; fails on any Doxygen warning
    ctest --test-dir build --output-on-failure -j "$jobs"
    ;;
  sanitize)
    cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
      -DNLGEO_WERROR=ON -DNLGEO_SANITIZE=ON -DNLGEO_BUILD_TESTS=ON >/dev/null
    cmake --build build-asan -j "$jobs"
    # The MPI runs that repeat the Release suite's comparisons on further scenes (about 4 minutes
    # of mpirun under ASan) run in Release only; the MPI code paths stay covered here by the Robin
    # ball on 1-3 ranks, the parallel fields, the option and failure tests, and the distributed
    # build's own test (threads as ranks).
    ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" UBSAN_OPTIONS=print_stacktrace=1 \
      ctest --test-dir build-asan --output-on-failure -j "$jobs" \
      -E "^Mpi[.](PureNeumann|BoxWithAFixedValueFace|MeshSceneCuts|ImplicitEuler|ExplicitEuler)"
    ;;
  peer)
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DNLGEO_BUILD_TESTS=OFF >/dev/null
    cmake --build build --target nlgeo -j "$jobs"
    /usr/bin/python3 scripts/peer_fem.py --shape ball --h 0.1 --degree 2 --json /tmp/nlgeo-peer-check.json >/dev/null
    echo "setup: the peer works ($(/usr/bin/python3 -c 'import dolfinx; print("DOLFINx", dolfinx.__version__)')); run"
    echo "       ./build/apps/nlgeo bench accuracy --peer"
    ;;
  format)
    # Debian's clang-format (14); fix a failure with: git ls-files '*.cpp' '*.hpp' | xargs clang-format -i
    git ls-files '*.cpp' '*.hpp' | xargs clang-format --dry-run -Werror --style=file
    echo "setup: every C++ source matches .clang-format"
    ;;
  fuzz)
    # tests/fuzz/README.md: only the sources the targets reach are compiled, with libFuzzer + ASan + UBSan.
    CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1" \
      -DNLGEO_FUZZ=ON -DNLGEO_BUILD_TESTS=OFF >/dev/null
    cmake --build build-fuzz --target fuzz_mesh fuzz_scene fuzz_expression -j "$jobs"
    bash tests/fuzz/run.sh build-fuzz
    ;;
  *)
    echo "usage: scripts/setup.sh run|test|sanitize|format|fuzz" >&2
    exit 2
    ;;
esac
