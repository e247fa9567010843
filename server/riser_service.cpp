#include "server/riser_service.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <stdexcept>

#include "casespec/case_file.h"
#include "casespec/derived.h"
#include "casespec/translate.h"
#include "casespec/validate.h"

namespace riser::server {

grpc::Status RiserServiceImpl::ValidateCase(grpc::ServerContext* /*context*/,
                                            const riser::v1::ValidateCaseRequest* request,
                                            riser::v1::ValidateCaseResponse* response) {
  riser::v1::Case c;
  if (request->has_case_()) {
    c = request->case_();
  } else if (request->source_case() == riser::v1::ValidateCaseRequest::kCaseTextproto) {
    const auto read = casespec::ParseCaseText(request->case_textproto(), "case_textproto");
    if (!read.ok()) {
      std::string msg;
      for (const auto& e : read.errors) msg += e.ToString() + "\n";
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, msg);
    }
    c = read.value;
  } else {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "source: give the case as `case` or as `case_textproto`");
  }
  std::string override_errors;
  for (const auto& o : request->overrides()) {
    for (const auto& e : casespec::ApplyOverride(c, o)) override_errors += e.ToString() + "\n";
  }
  if (!override_errors.empty()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, override_errors);
  }
  const auto violations = casespec::Validate(c);
  response->set_valid(violations.empty());
  for (const auto& v : violations) {
    auto* out = response->add_violations();
    out->set_rule_id(v.rule_id);
    out->set_path(v.path);
    out->set_value(v.value);
    out->set_message(v.ToString());
  }
  response->set_case_sha256(casespec::CaseSha256(c));
  if (violations.empty()) {
    const auto p = casespec::ToSolverParams(c);
    response->set_derived(casespec::FormatDerived(p, casespec::Derive(p)));
  }
  *response->mutable_resolved_case() = c;
  return grpc::Status::OK;
}

RiserServer::RiserServer(const ServerOptions& options) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen, grpc::InsecureServerCredentials(), &port_);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  builder.RegisterService(&service_);
  server_ = builder.BuildAndStart();
  if (!server_ || port_ == 0) {
    throw std::runtime_error("--listen " + options.listen + ": cannot listen there");
  }
}

RiserServer::~RiserServer() {
  if (server_) server_->Shutdown();
}

}  // namespace riser::server
