#include "worker/local_run.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <system_error>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <unistd.h>

#include "casespec/case_file.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "solver/errors.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"
#include "solver/scene_box.h"
#include "solver/scene_gas_channel.h"
#include "solver/scene_single_parcel.h"
#include "store/h5_file.h"
#include "store/xdmf.h"
#include "worker/checkpoint.h"
#include "worker/progress.h"
#include "worker/result_writer.h"

namespace riser::worker {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitBadInput = 2;
constexpr int kExitFailed = 3;

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// An outcome whose message is also printed to stderr, as `riser-worker --case` reports.
LocalRunOutcome Ended(RunEnd end, int exit_code, const std::string& message) {
  LocalRunOutcome r;
  r.end = end;
  r.exit_code = exit_code;
  r.message = message;
  if (!message.empty()) std::cerr << message << (message.back() == '\n' ? "" : "\n");
  return r;
}

LocalRunOutcome BadInput(const std::string& message) {
  return Ended(RunEnd::kBadInput, kExitBadInput, message);
}

}  // namespace

int RunLocal(const LocalRunOptions& o) { return RunLocalCase(o).exit_code; }

LocalRunOutcome RunLocalCase(const LocalRunOptions& o) {
  casespec::ReadResult read;
  std::string source = o.case_path;
  if (!o.restart_path.empty()) {
    // The case comes from the checkpoint, exactly as it was run (overrides and seed applied).
    if (!o.case_path.empty() || !o.overrides.empty() || o.seed) {
      return BadInput(
          "--restart: the case, overrides and seed come from the checkpoint; do not give "
          "--case, --set or --seed with it");
    }
    try {
      store::H5Reader r(o.restart_path);
      read = casespec::ParseCaseText(r.ReadStringAttribute("/", "case_textproto"), o.restart_path);
    } catch (const std::exception& e) {
      return BadInput("--restart " + o.restart_path + ": " + e.what());
    }
    source = o.restart_path;
  } else if (!o.case_text.empty()) {
    if (!o.case_path.empty() || !o.overrides.empty()) {
      return BadInput("a case given as text takes no case file and no overrides");
    }
    read = casespec::ParseCaseText(o.case_text, o.case_source);
    source = o.case_source;
  } else if (o.case_path.empty()) {
    return BadInput("--case: a case file is required (or --restart CHECKPOINT)");
  } else {
    read = casespec::ReadCaseWithOverrides(o.case_path, o.overrides);
  }
  if (!read.ok()) {
    std::string message;
    for (const auto& e : read.errors) message += e.ToString() + "\n";
    return BadInput(message);
  }
  riser::v1::Case c = read.value;
  if (o.seed) c.set_seed(*o.seed);
  const auto violations = casespec::Validate(c);
  if (!violations.empty()) {
    std::string message;
    for (const auto& v : violations) message += source + ": " + v.ToString() + "\n";
    message += source + ": " + std::to_string(violations.size()) + " error(s); nothing was run";
    return BadInput(message);
  }
  if (o.out_path.empty()) {
    return BadInput("--out: a result file path is required");
  }
  {
    // Checked before the run, not after it: a result that cannot be written would waste the run.
    std::filesystem::path dir = std::filesystem::path(o.out_path).parent_path();
    if (dir.empty()) dir = ".";
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) {
      return BadInput("--out = " + o.out_path + ": the directory " + dir.string() +
                      " does not exist (create it first)");
    }
    if (::access(dir.c_str(), W_OK) != 0) {
      return BadInput("--out = " + o.out_path + ": the directory " + dir.string() +
                      " is not writable");
    }
  }
  if (o.threads < 1) {
    return BadInput("--threads = " + std::to_string(o.threads) + ": must be >= 1");
  }
#ifdef _OPENMP
  omp_set_num_threads(o.threads);
#endif
  const solver::CaseParams p = casespec::ToSolverParams(c);
  RunIdentity id;
  id.case_textproto = casespec::CanonicalText(c);
  id.case_sha256 = casespec::CaseSha256(c);
  id.seed = p.seed;
  const auto t0 = std::chrono::steady_clock::now();
  LocalRunOutcome done;
  done.end = RunEnd::kDone;
  done.exit_code = kExitOk;
  try {
    switch (p.scene) {
      case solver::Scene::kRiser: {
        solver::RiserSimulation sim(p);
        solver::RiserSampler sampler(p, sim.fields().grid);
        if (!o.restart_path.empty()) {
          store::H5Reader r(o.restart_path);
          H5StateReader sr(r);
          sim.Load(sr);
          sampler.Load(sr);
          std::cerr << "restarted from " << o.restart_path << " at step " << sim.step()
                    << " (t = " << sim.time_s() << " s)\n";
        }
        const std::string checkpoint =
            o.checkpoint_path.empty() ? o.out_path + ".checkpoint.h5" : o.checkpoint_path;
        auto last_checkpoint = std::chrono::steady_clock::now();
        ProgressReporter progress(p.name, p.end_time_s);
        const double eps_t = 1e-12 * p.end_time_s;
        while (sim.time_s() < p.end_time_s - eps_t) {
          const double dt = std::min(sim.NextDt(), p.end_time_s - sim.time_s());
          sim.Step(dt);
          sampler.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(),
                            sim.collisions_on() ? &sim.dsmc() : nullptr);
          sampler.RecordWallImpulse(sim.push().state().wall_impulse_y);
          if (o.progress) progress.Update(sim.step(), sim.time_s());
          if (o.on_step) o.on_step(sim.step(), sim.time_s(), p.end_time_s);
          if (o.abort_requested != nullptr && o.abort_requested->load()) {
            LocalRunOutcome r = Ended(
                RunEnd::kAborted, kExitFailed,
                "run aborted at step " + std::to_string(sim.step()) + "; nothing was written");
            r.step = sim.step();
            r.time_s = sim.time_s();
            return r;
          }
          const bool stop = o.stop_requested != nullptr && o.stop_requested->load();
          if (stop || (o.stop_at_step > 0 && sim.step() == o.stop_at_step)) {
            WriteCheckpoint(checkpoint, id.case_textproto, id.case_sha256, sim, sampler);
            std::cerr << "checkpoint " << checkpoint << " written at step " << sim.step()
                      << " (t = " << sim.time_s() << " s); stopped as asked\n";
            LocalRunOutcome r;
            r.end = RunEnd::kCheckpointed;
            r.exit_code = kExitOk;
            r.step = sim.step();
            r.time_s = sim.time_s();
            return r;
          }
          if (o.checkpoint_every_s > 0 && Since(last_checkpoint) >= o.checkpoint_every_s) {
            WriteCheckpoint(checkpoint, id.case_textproto, id.case_sha256, sim, sampler);
            last_checkpoint = std::chrono::steady_clock::now();
          }
        }
        if (o.progress) progress.Finish(sim.step(), sim.time_s());
        done.step = sim.step();
        done.time_s = sim.time_s();
        id.steps = sim.step();
        id.wall_time_s = Since(t0);
        const RiserAnalysis analysis = AnalyzeRiser(p, sim, sampler);
        store::H5Writer w(o.out_path);
        WriteIdentity(w, id);
        const auto groups = WriteRiser(w, p, sim, sampler, analysis);
        w.Commit();
        if (!groups.empty()) {
          store::XdmfLayout layout;
          layout.nx = p.nx;
          layout.ny = p.ny;
          layout.dx_m = p.width_m / p.nx;
          layout.dy_m = p.height_m / p.ny;
          layout.h5_file = std::filesystem::path(o.out_path).filename().string();
          layout.fields = {"eps_s", "ug_x", "ug_y", "vp_x", "vp_y"};
          for (std::size_t k = 0; k < groups.size(); ++k) {
            layout.snapshots.push_back({sampler.snapshots()[k].time_s, groups[k]});
          }
          store::WriteXdmf(std::filesystem::path(o.out_path).replace_extension(".xmf").string(),
                           layout);
        }
        break;
      }
      case solver::Scene::kPeriodicBox: {
        const double dt = p.adaptive_dt ? p.dt_max_s : p.fixed_dt_s;
        const int steps = static_cast<int>(std::ceil(p.end_time_s / dt - 1e-9));
        const int every = std::max(1, static_cast<int>(std::lround(1.0 / (p.sample_rate_hz * dt))));
        const auto samples = solver::RunBoxCooling(p, dt, steps, every);
        id.steps = static_cast<std::uint64_t>(steps);
        id.wall_time_s = Since(t0);
        store::H5Writer w(o.out_path);
        WriteIdentity(w, id);
        WriteBox(w, samples);
        w.Commit();
        break;
      }
      case solver::Scene::kSingleParcel: {
        const auto track = solver::RunSingleParcel(p);
        id.steps = track.empty() ? 0 : track.size() - 1;
        id.wall_time_s = Since(t0);
        store::H5Writer w(o.out_path);
        WriteIdentity(w, id);
        WriteSingleParcel(w, track);
        w.Commit();
        break;
      }
      case solver::Scene::kGasChannel: {
        solver::GasFields fields(solver::GridOfCase(p));
        const auto r = solver::RunGasChannel(p, fields);
        id.steps = r.steps;
        id.wall_time_s = Since(t0);
        store::H5Writer w(o.out_path);
        WriteIdentity(w, id);
        WriteGrid(w, fields.grid);
        WriteGasChannel(w, r);
        w.Commit();
        break;
      }
    }
  } catch (const solver::DivergenceError& e) {
    LocalRunOutcome r = Ended(RunEnd::kDiverged, kExitFailed, e.what());
    std::cerr << source << ": no result was written\n";
    r.step = e.step();
    r.time_s = e.time_s();
    return r;
  } catch (const std::exception& e) {
    return Ended(RunEnd::kFailed, kExitFailed, source + ": run failed: " + e.what());
  }
  std::cerr << "result: " << o.out_path << "\n";
  return done;
}

}  // namespace riser::worker
