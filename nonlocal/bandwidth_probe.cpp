#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <algorithm>
#include <chrono>
#include <string>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/bandwidth_probe.hpp>

namespace nlgeo {

BandwidthProbe::BandwidthProbe(std::size_t array_bytes) : size_(array_bytes / sizeof(double)) {
  if (array_bytes < (std::size_t{1} << 20))
    throw ParameterError("the bandwidth probe needs arrays of at least 1 MiB (got " + std::to_string(array_bytes) +
                         " bytes); smaller ones stay in cache");
  // Uninitialised storage, first touched by the threads that will stream it.
  a_.reset(new double[size_]);
  b_.reset(new double[size_]);
  c_.reset(new double[size_]);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, size_),
      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          a_[i] = 0.0;
          b_[i] = 1.0;
          c_[i] = 2.0;
        }
      },
      tbb::static_partitioner());
}

double BandwidthProbe::triad() {
  const double s = 3.0;
  const auto t0 = std::chrono::steady_clock::now();
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, size_),
      [&](const tbb::blocked_range<std::size_t>& r) {
        double* __restrict a = a_.get();
        const double* __restrict b = b_.get();
        const double* __restrict c = c_.get();
        for (std::size_t i = r.begin(); i != r.end(); ++i) a[i] = b[i] + s * c[i];
      },
      tbb::static_partitioner());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (a_[size_ / 2] != 7.0) throw ParameterError("the bandwidth probe computed a wrong triad; the measurement is void");
  return seconds;
}

BandwidthProbeResult measure_streaming_bandwidth(const BandwidthProbeOptions& options) {
  if (options.repeat < 1) throw ParameterError("the bandwidth probe needs repeat >= 1, got " + std::to_string(options.repeat));
  BandwidthProbe probe(options.array_bytes);
  probe.triad();  // warm-up: threads started
  BandwidthProbeResult result;
  result.bytes = probe.bytes_per_triad();
  result.seconds = 1e300;
  for (int k = 0; k < options.repeat; ++k) result.seconds = std::min(result.seconds, probe.triad());
  result.bytes_per_second = static_cast<double>(result.bytes) / result.seconds;
  return result;
}

}  // namespace nlgeo
