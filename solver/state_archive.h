// Named arrays and scalars that make up a run's restartable state. The solver writes and reads
// its state through this interface only; the worker backs it with an HDF5 file (the solver does
// not link HDF5). Doubles are stored bit for bit, so a restarted run continues with the same bits.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace riser::solver {

class StateWriter {
 public:
  virtual ~StateWriter() = default;
  virtual void PutDoubles(const std::string& name, const std::vector<double>& v) = 0;
  virtual void PutInts(const std::string& name, const std::vector<std::int64_t>& v) = 0;
  void PutDouble(const std::string& name, double v) { PutDoubles(name, {v}); }
  void PutInt(const std::string& name, std::int64_t v) { PutInts(name, {v}); }
  void PutU64s(const std::string& name, const std::vector<std::uint64_t>& v) {
    PutInts(name, std::vector<std::int64_t>(v.begin(), v.end()));
  }
};

class StateReader {
 public:
  virtual ~StateReader() = default;
  virtual bool Has(const std::string& name) const = 0;
  // Throw std::runtime_error naming the entry when it is missing.
  virtual std::vector<double> GetDoubles(const std::string& name) const = 0;
  virtual std::vector<std::int64_t> GetInts(const std::string& name) const = 0;
  double GetDouble(const std::string& name) const { return GetDoubles(name).at(0); }
  std::int64_t GetInt(const std::string& name) const { return GetInts(name).at(0); }
  std::vector<std::uint64_t> GetU64s(const std::string& name) const {
    const auto v = GetInts(name);
    return std::vector<std::uint64_t>(v.begin(), v.end());
  }
};

}  // namespace riser::solver
