# The app library (scenes, the planner, the sdf and solve jobs, reports), the benchmarks behind
# `nlgeo bench`, and the command line. Tests and the Python module link the app library directly.
add_subdirectory(common)
add_subdirectory(bench)
add_subdirectory(cli)
