// A streaming memory-bandwidth probe: the STREAM triad a = b + s·c over arrays far larger than the
// caches, run on all threads (TBB). Benchmarks divide a memory-bound kernel's effective bandwidth
// by this figure, measured in the same process (and interleaved with the kernel's own timings),
// so the ratio does not depend on the machine nor on what else it is doing at the time.
#pragma once

#include <cstddef>
#include <memory>

namespace nlgeo {

/// The probe's arrays, allocated and first touched once; each triad() is one timed pass.
class BandwidthProbe {
 public:
  /// @param array_bytes bytes of each of the three arrays (default 128 MiB: far beyond any cache)
  /// @throw ParameterError when array_bytes < 1 MiB (such arrays stay in cache).
  explicit BandwidthProbe(std::size_t array_bytes = std::size_t{128} << 20);

  /// One triad a = b + 3c, split evenly over the threads TBB allows (the same split as the first
  /// touch, so pages sit near the thread that streams them); returns its seconds.
  /// @throw ParameterError if the result is wrong (the measurement would be void).
  double triad();

  /// Bytes one triad moves by the STREAM convention: 24 per element (read b and c, write a; the
  /// write-allocate read of a is not counted, as in STREAM).
  std::size_t bytes_per_triad() const { return 3 * size_ * sizeof(double); }

 private:
  std::size_t size_;
  std::unique_ptr<double[]> a_, b_, c_;
};

/// Options of measure_streaming_bandwidth.
struct BandwidthProbeOptions {
  /// Bytes of each of the three arrays.
  std::size_t array_bytes = std::size_t{128} << 20;
  /// Timed triads (after one untimed warm-up); the fastest is reported.
  int repeat = 5;
};

/// The result of measure_streaming_bandwidth.
struct BandwidthProbeResult {
  /// Bytes one triad moves (STREAM convention, see BandwidthProbe::bytes_per_triad).
  std::size_t bytes = 0;
  /// Seconds of the fastest triad.
  double seconds = 0.0;
  /// bytes / seconds.
  double bytes_per_second = 0.0;
};

/// Best of `repeat` triads on a fresh BandwidthProbe.
/// @throw ParameterError when array_bytes < 1 MiB or repeat < 1.
BandwidthProbeResult measure_streaming_bandwidth(const BandwidthProbeOptions& options = {});

}  // namespace nlgeo
