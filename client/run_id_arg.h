// An ID argument of a service command: a run ("run-<n>") or an ensemble ("ens-<n>"), as
// store/run_ids.h defines them.
#pragma once

#include <ostream>
#include <string>

#include "client/command.h"
#include "store/run_ids.h"

namespace riser::client {

enum class IdKind { kRun, kEnsemble, kBad };

inline IdKind IdKindOf(const std::string& id) {
  if (store::ParseRunName(id)) return IdKind::kRun;
  if (store::ParseEnsembleName(id)) return IdKind::kEnsemble;
  return IdKind::kBad;
}

// Writes why `id` is not an id the command takes; returns kExitBadInput.
inline int BadId(const std::string& id, std::ostream& err,
                 const char* allowed = "ens-<n> or run-<n>") {
  err << "riser: id '" << id << "': must be " << allowed << " (e.g. ens-1, run-3)\n";
  return kExitBadInput;
}

}  // namespace riser::client
