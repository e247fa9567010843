#include "worker/checkpoint.h"

namespace riser::worker {

void WriteCheckpoint(const std::string& path, const std::string& case_textproto,
                     const std::string& case_sha256, const solver::RiserSimulation& sim,
                     const solver::RiserSampler& sampler) {
  store::H5Writer w(path);
  w.SetAttribute("/", "case_textproto", case_textproto);
  w.SetAttribute("/", "case_sha256", case_sha256);
  w.SetAttribute("/", "checkpoint_step", static_cast<std::int64_t>(sim.step()));
  w.SetAttribute("/", "checkpoint_time_s", sim.time_s());
  H5StateWriter sw(w);
  sim.Save(sw);
  sampler.Save(sw);
  w.Commit();
}

}  // namespace riser::worker
