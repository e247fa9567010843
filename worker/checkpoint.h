// Checkpoints of a local run: the solver's and the sampler's restartable state in an HDF5 file
// (under /state, bit for bit), with the case text and seed as root attributes, written atomically.
#pragma once

#include <string>

#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"
#include "solver/state_archive.h"
#include "store/h5_file.h"

namespace riser::worker {

class H5StateWriter : public solver::StateWriter {
 public:
  explicit H5StateWriter(store::H5Writer& w) : w_(w) {}
  void PutDoubles(const std::string& name, const std::vector<double>& v) override {
    w_.WriteVector("/state/" + name, v);
  }
  void PutInts(const std::string& name, const std::vector<std::int64_t>& v) override {
    w_.WriteVectorInt("/state/" + name, v);
  }

 private:
  store::H5Writer& w_;
};

class H5StateReader : public solver::StateReader {
 public:
  explicit H5StateReader(const store::H5Reader& r) : r_(r) {}
  bool Has(const std::string& name) const override { return r_.Exists("/state/" + name); }
  std::vector<double> GetDoubles(const std::string& name) const override {
    return r_.ReadVector("/state/" + name);
  }
  std::vector<std::int64_t> GetInts(const std::string& name) const override {
    return r_.ReadVectorInt("/state/" + name);
  }

 private:
  const store::H5Reader& r_;
};

// Writes the checkpoint of (sim, sampler) for the case text to path.
void WriteCheckpoint(const std::string& path, const std::string& case_textproto,
                     const std::string& case_sha256, const solver::RiserSimulation& sim,
                     const solver::RiserSampler& sampler);

}  // namespace riser::worker
