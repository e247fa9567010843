// Soong et al.'s cluster criterion (Sec. 4 of the seed paper, Fig. 14): a cluster is a stretch of
// time in which the local solids fraction exceeds its time mean by more than k standard deviations.
//
// Conventions (the paper leaves them open):
// - The signal is sampled at t_i = i / rate_hz, i = 0..N-1, and the observation time is
//   T = N / rate_hz: every sample stands for one sampling interval, as a measured record of N
//   samples at rate fs lasts N / fs.
// - "Exceeds" is strict: a sample is inside a cluster when eps_s > threshold.
// - Crossing times are linearly interpolated between the two samples that bracket the threshold,
//   so durations are not quantised to the sampling interval. For a rectangular pulse of m samples
//   over a flat baseline and a threshold halfway up, the duration is exactly m / fs.
// - A cluster that is already under way at the record's start, or still under way at its end, has
//   an unknown duration. Such edge clusters are left out of every statistic (count, durations,
//   time fraction, frequency, mean eps_s) and only counted in `edge_clusters_dropped`; the
//   observation time stays T. Including them truncated would bias the mean duration low, and a
//   long record makes the loss negligible.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace riser::analysis {

// One detected cluster: from the interpolated up-crossing to the next down-crossing.
struct Cluster {
  double start_s = 0;     // up-crossing time of the threshold, s from the first sample
  double end_s = 0;       // down-crossing time, s
  double peak_s = 0;      // time of the largest sample inside the cluster, s
  double peak_eps_s = 0;  // largest sample inside the cluster (signal units, eps_s for probes)
  double mean_eps_s = 0;  // mean of the samples inside the cluster
  std::size_t first = 0;  // index of the first sample above the threshold
  std::size_t last = 0;   // index of the last sample above the threshold (inclusive)
  double duration_s() const { return end_s - start_s; }  // tau_c = T_b - T_a
};

// Per-signal cluster statistics of Sec. 4.
struct ClusterStats {
  double sigma_multiplier = 2;            // k in threshold = mean + k sigma (Soong et al.: 2)
  double mean = 0;                        // time mean of the signal
  double stddev = 0;                      // sample standard deviation (divisor N - 1)
  double threshold = 0;                   // mean + k stddev
  double observation_s = 0;               // T = N / rate_hz, s
  std::size_t count = 0;                  // n: complete clusters (edge clusters excluded)
  double mean_duration_s = 0;             // Eq. (34): sum tau_ci / n, s; 0 when count == 0
  double total_duration_s = 0;            // sum tau_ci, s
  double time_fraction = 0;               // total cluster time / T (see DetectClusters on Eq. 35)
  double frequency_hz = 0;                // lambda_c = n / T, clusters per second
  double mean_eps_s_in_cluster = 0;       // mean of all samples inside complete clusters; 0 if none
  std::size_t edge_clusters_dropped = 0;  // clusters cut by the record's start or end (0..2)
  std::vector<Cluster> clusters;          // the complete clusters in time order
};

// Soong's criterion (Fig. 14) with threshold mean + k sigma, Eq. (34) mean duration, time fraction
// and frequency. Eq. (35) as printed, F_c = tau_bar_c / tau, divides the *mean* duration by the
// observation time; the text defines F_c as the ratio of the *total* cluster time to the
// observation time, which is what is computed here (the printed form is a misprint: it would make
// F_c shrink as more clusters are found). Requires N >= 2 and rate_hz > 0 (std::invalid_argument).
ClusterStats DetectClusters(std::span<const double> eps_s, double rate_hz,
                            double sigma_multiplier = 2.0);

// Excursions above a fixed level: returns each maximal run of samples > level that starts and ends
// inside the record (the same crossing and edge rules as DetectClusters); the number of runs cut
// by the record's ends goes to *edge_excursions when given.
std::vector<Cluster> FindExcursions(std::span<const double> x, double rate_hz, double level,
                                    std::size_t* edge_excursions = nullptr);

}  // namespace riser::analysis
