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

// The bounds of a request (docs/service.md, "Bounded cost"); beyond them INVALID_ARGUMENT names the
// field, the value and the bound.
inline constexpr std::uint32_t kMaxRunsPerEnsemble = 10000;  // sweep points x seeds
inline constexpr std::uint32_t kDefaultMaxAttempts = 3;
inline constexpr std::uint32_t kMaxAttemptsLimit = 20;
inline constexpr std::size_t kMaxCaseTextBytes = 256 << 10;    // case text, as sent and resolved
inline constexpr std::size_t kMaxDescriptionBytes = 64 << 10;  // Case.description
inline constexpr int kMaxProbes = 64;                          // Case.probes
inline constexpr std::size_t kMaxLabelBytes = 1024;            // SubmitEnsembleRequest.label
inline constexpr std::size_t kMaxIdempotencyKeyBytes = 256;    // idempotency_key
// Runs x resolved case bytes of one submission: each run's resolved text is printed once to hash
// it when submitted, and again when the run is leased.
inline constexpr std::uint64_t kMaxResolvedBytesPerEnsemble = 256ull << 20;

// Reads the case of a request (message or text) and applies the overrides in order. Parse errors
// of the text or an override are INVALID_ARGUMENT with source:line:column; so is a case beyond the
// bounds above (text size, description size, probe count).
grpc::Status ResolveCase(const riser::v1::Case* message, const std::string* text,
                         const google::protobuf::RepeatedPtrField<std::string>& overrides,
                         riser::v1::Case* out);

// The case of one sweep point: `ensemble_case_text` (the ensemble's canonical case text) read back
// and the sweep values applied in order. Every run's resolved case is built through here, when it
// is planned and when it is leased, so both give the same bytes. A value that does not apply is
// INVALID_ARGUMENT naming the path.
grpc::Status PointCase(const std::string& ensemble_case_text,
                       const std::vector<store::SweepValue>& values, riser::v1::Case* out);

// The resolved case text of a run: the point's case with `seed`, canonical text.
std::string RunCaseText(riser::v1::Case point_case, std::uint64_t seed);

// The resolved case text a leased run is given: the verbatim text of a run stored before schema
// version 3, else rebuilt with PointCase and RunCaseText. INTERNAL when its SHA-256 is not the
// run's case_sha256 (the run must not run a different case from the one submitted).
grpc::Status LeaseCaseText(const store::LeaseGrant& grant, std::string* text);

// The axis values of sweep point k (the Cartesian product, first axis slowest).
std::vector<store::SweepValue> SweepPointValues(const std::vector<store::SweepAxis>& axes,
                                                std::uint32_t k);

// The plan of an ensemble: INVALID_ARGUMENT listing every problem (each violation with its sweep
// point), or OK and the ensemble with its runs in index order (sweep point major, seed index
// minor). The runs carry their seeds, sweep values and case hashes, not their case texts: one
// resolved text exists at a time while planning.
grpc::Status PlanEnsemble(const riser::v1::SubmitEnsembleRequest& request, store::NewEnsemble* out);

}  // namespace riser::server
