// Turning a SubmitEnsembleRequest into the runs to queue: the case read and overridden exactly as
// ValidateCase does, every sweep point resolved (casespec::ApplyOverride) and validated, and every
// run's seed and resolved case text worked out. Nothing here touches the database.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <string>
#include <vector>

#include "riser/v1/service.pb.h"
#include "store/queue_db.h"

namespace riser::server {

inline constexpr std::uint32_t kMaxRunsPerEnsemble = 10000;
inline constexpr std::uint32_t kDefaultMaxAttempts = 3;
inline constexpr std::uint32_t kMaxAttemptsLimit = 20;

// Reads the case of a request (message or text) and applies the overrides in order. Parse errors
// of the text or an override are INVALID_ARGUMENT with source:line:column.
grpc::Status ResolveCase(const riser::v1::Case* message, const std::string* text,
                         const google::protobuf::RepeatedPtrField<std::string>& overrides,
                         riser::v1::Case* out);

// The axis values of sweep point k (the Cartesian product, first axis slowest).
std::vector<store::SweepValue> SweepPointValues(const std::vector<store::SweepAxis>& axes,
                                                std::uint32_t k);

// The plan of an ensemble: INVALID_ARGUMENT listing every problem (each violation with its sweep
// point), or OK and the ensemble with its runs in index order (sweep point major, seed index
// minor).
grpc::Status PlanEnsemble(const riser::v1::SubmitEnsembleRequest& request, store::NewEnsemble* out);

}  // namespace riser::server
