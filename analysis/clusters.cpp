#include "analysis/clusters.h"

#include <stdexcept>

#include "analysis/statistics.h"

namespace riser::analysis {
namespace {

// Time (s) at which the straight line through (i-1, a) and (i, b) reaches the level; a != b is
// guaranteed by the caller because one sample is above the level and the other is not.
double CrossingTime(std::size_t i, double a, double b, double level, double rate_hz) {
  const double frac = (level - a) / (b - a);
  return (static_cast<double>(i - 1) + frac) / rate_hz;
}

}  // namespace

std::vector<Cluster> FindExcursions(std::span<const double> x, double rate_hz, double level,
                                    std::size_t* edge_excursions) {
  std::vector<Cluster> out;
  std::size_t edges = 0;
  const std::size_t n = x.size();
  std::size_t i = 0;
  // A record that opens above the level: skip that excursion, its start is unknown.
  if (n > 0 && x[0] > level) {
    ++edges;
    while (i < n && x[i] > level) ++i;
  }
  while (i < n) {
    if (x[i] <= level) {
      ++i;
      continue;
    }
    // x[i-1] <= level < x[i]: an up-crossing (i >= 1 here).
    Cluster c;
    c.first = i;
    c.start_s = CrossingTime(i, x[i - 1], x[i], level, rate_hz);
    double sum = 0;
    std::size_t peak = i;
    while (i < n && x[i] > level) {
      sum += x[i];
      if (x[i] > x[peak]) peak = i;
      ++i;
    }
    if (i == n) {  // still above the level when the record ends: unknown end
      ++edges;
      break;
    }
    c.last = i - 1;
    c.end_s = CrossingTime(i, x[i - 1], x[i], level, rate_hz);
    c.peak_s = static_cast<double>(peak) / rate_hz;
    c.peak_eps_s = x[peak];
    c.mean_eps_s = sum / static_cast<double>(c.last - c.first + 1);
    out.push_back(c);
  }
  if (edge_excursions) *edge_excursions = edges;
  return out;
}

ClusterStats DetectClusters(std::span<const double> eps_s, double rate_hz,
                            double sigma_multiplier) {
  if (eps_s.size() < 2) throw std::invalid_argument("cluster detection needs at least 2 samples");
  if (!(rate_hz > 0)) throw std::invalid_argument("sampling rate must be > 0");
  ClusterStats s;
  s.sigma_multiplier = sigma_multiplier;
  const SampleStats summary = Summarize(eps_s);
  s.mean = summary.mean;
  s.stddev = summary.stddev;
  s.threshold = s.mean + sigma_multiplier * s.stddev;
  s.observation_s = static_cast<double>(eps_s.size()) / rate_hz;
  s.clusters = FindExcursions(eps_s, rate_hz, s.threshold, &s.edge_clusters_dropped);
  s.count = s.clusters.size();
  // mean eps_s in clusters is sample-weighted (every sample is one sampling interval of cluster
  // time), i.e. the time-averaged concentration of the cluster phase, not a mean of per-cluster
  // means.
  double eps_sum = 0;
  std::size_t eps_samples = 0;
  for (const Cluster& c : s.clusters) {
    s.total_duration_s += c.duration_s();
    const std::size_t m = c.last - c.first + 1;
    eps_sum += c.mean_eps_s * static_cast<double>(m);
    eps_samples += m;
  }
  if (s.count > 0) {
    s.mean_duration_s = s.total_duration_s / static_cast<double>(s.count);  // Eq. (34)
    s.mean_eps_s_in_cluster = eps_sum / static_cast<double>(eps_samples);
  }
  s.time_fraction = s.total_duration_s / s.observation_s;
  s.frequency_hz = static_cast<double>(s.count) / s.observation_s;
  return s;
}

}  // namespace riser::analysis
