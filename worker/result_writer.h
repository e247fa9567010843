// Writes what a run measured into the HDF5 result layout (a public contract: names are only ever
// added). Root attributes: case_textproto, case_sha256, seed, solver_version, wall_time_s, steps;
// also build_isa, the instruction set of the build (CMake's RISER_ISA), on which the bits depend.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "solver/case_params.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"
#include "solver/scene_box.h"
#include "solver/scene_gas_channel.h"
#include "solver/scene_single_parcel.h"
#include "store/h5_file.h"
#include "worker/result_analysis.h"

namespace riser::worker {

inline constexpr const char* kSolverVersion = "riser 0.3.0";

// The instruction-set level this build was compiled for (CMake's RISER_ISA level, or "compiler
// default"): the build_isa attribute of every result it writes.
const char* BuildIsa();

struct RunIdentity {
  std::string case_textproto;  // canonical text of the case as run (overrides applied)
  std::string case_sha256;
  std::uint64_t seed = 0;
  double wall_time_s = 0;
  std::uint64_t steps = 0;
};

void WriteIdentity(store::H5Writer& w, const RunIdentity& id);
void WriteGrid(store::H5Writer& w, const solver::Grid& g);

// The writers only write: what a riser result derives from its signals is computed before, by
// AnalyzeRiser and AnalyzeProbe (worker/result_analysis.h).
//
// One probe: /probes/NAME (the signal, its window and averaging, and the counting noise its
// parcels imply), and the analysis of its eps_s with the noise null model: /clusters/NAME,
// /spectra/NAME, /wavelet/NAME (docs/analysis.md; the layout is docs/report.md's).
void WriteProbe(store::H5Writer& w, const solver::CaseParams& p, const solver::ProbeSignal& probe,
                const ProbeAnalysis& analysis, double time_origin_s);

// Riser: /grid, /mean, /probes, /clusters, /spectra, /wavelet, /granular, /collisions, /tracks,
// /snapshots, /histograms, /mass_balance, /timings. `analysis` is AnalyzeRiser(p, sim, sampler).
// Returns the snapshot groups written.
std::vector<std::string> WriteRiser(store::H5Writer& w, const solver::CaseParams& p,
                                    const solver::RiserSimulation& sim,
                                    const solver::RiserSampler& sampler,
                                    const RiserAnalysis& analysis);

// Periodic box: /box/time, /box/theta, /box/theta_rot, /box/collisions.
void WriteBox(store::H5Writer& w, const std::vector<solver::BoxCoolingSample>& samples);

// Single parcel: its track under /tracks/0 (t, x, y, vx, vy, omega).
void WriteSingleParcel(store::H5Writer& w, const std::vector<solver::TrackPoint>& track);

// Gas channel: outlet velocity profile, width-averaged pressure and the convergence history.
void WriteGasChannel(store::H5Writer& w, const solver::GasChannelResult& r);

}  // namespace riser::worker
