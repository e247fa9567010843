// riser-server in process on a loopback port picked by the OS, with a real gRPC client.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <grpcpp/generic/generic_stub.h>
#include "riser/v1/service.grpc.pb.h"
#include "server/riser_service.h"
#include "service_test_util.h"

namespace riser::server {
namespace {

using riser::test_util::CaseText;

// ValidateCase needs a token of either role (service.proto); the client's is used here.
class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fixture_ = std::make_unique<riser::test_util::ServerFixture>();
    channel_ = fixture_->channel();
    stub_ = riser::v1::Riser::NewStub(channel_);
  }
  std::unique_ptr<riser::test_util::ServerFixture> fixture_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<riser::v1::Riser::Stub> stub_;
};

// A context with the client token; ValidateCase accepts either role.
class ClientContext : public grpc::ClientContext {
 public:
  ClientContext() {
    AddMetadata("authorization", rpc::BearerValue(riser::test_util::kClientToken));
  }
};

TEST_F(ServerTest, ValidCaseReturnsHashAndDerivedQuantities) {
  riser::v1::ValidateCaseRequest req;
  req.set_case_textproto(CaseText("riser_table1"));
  riser::v1::ValidateCaseResponse resp;
  ClientContext ctx;
  ASSERT_TRUE(stub_->ValidateCase(&ctx, req, &resp).ok());
  EXPECT_TRUE(resp.valid());
  EXPECT_EQ(resp.case_sha256().size(), 64u);
  EXPECT_NE(resp.derived().find("solids flux Gs"), std::string::npos);
}

TEST_F(ServerTest, InvalidCaseListsEveryViolationWithItsRule) {
  riser::v1::ValidateCaseRequest req;
  req.set_case_textproto(CaseText("riser_table1"));
  req.add_overrides("particles.diameter_m=-0.0001");
  req.add_overrides("particles.restitution=2");
  riser::v1::ValidateCaseResponse resp;
  ClientContext ctx;
  ASSERT_TRUE(stub_->ValidateCase(&ctx, req, &resp).ok());
  EXPECT_FALSE(resp.valid());
  ASSERT_GE(resp.violations_size(), 2);
  EXPECT_EQ(resp.violations(0).rule_id(), "particles.diameter_m.min");
  EXPECT_NE(resp.violations(0).message().find("must be > 0"), std::string::npos);
  EXPECT_DOUBLE_EQ(resp.resolved_case().particles().restitution(), 2.0);
}

TEST_F(ServerTest, MalformedTextAndBadOverrideAreInvalidArgumentWithPosition) {
  riser::v1::ValidateCaseRequest req;
  req.set_case_textproto("name: \"x\"\ngeometry { width_m: abc }\n");
  riser::v1::ValidateCaseResponse resp;
  ClientContext ctx;
  const auto st = stub_->ValidateCase(&ctx, req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("case_textproto:2:21"), std::string::npos)
      << st.error_message();
  riser::v1::ValidateCaseRequest req2;
  req2.set_case_textproto(CaseText("riser_demo"));
  req2.add_overrides("gas.nope=1");
  ClientContext ctx2;
  const auto st2 = stub_->ValidateCase(&ctx2, req2, &resp);
  EXPECT_EQ(st2.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st2.error_message().find("--set:1:5"), std::string::npos) << st2.error_message();
  riser::v1::ValidateCaseRequest empty;
  ClientContext ctx3;
  EXPECT_EQ(stub_->ValidateCase(&ctx3, empty, &resp).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ServerTest, ValidateCaseAcceptsTheWorkerTokenToo) {
  riser::v1::ValidateCaseRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  riser::v1::ValidateCaseResponse resp;
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", rpc::BearerValue(riser::test_util::kWorkerToken));
  EXPECT_TRUE(stub_->ValidateCase(&ctx, req, &resp).ok());
  grpc::ClientContext none;
  EXPECT_EQ(stub_->ValidateCase(&none, req, &resp).error_code(), grpc::StatusCode::UNAUTHENTICATED);
}

TEST_F(ServerTest, StandardHealthServiceReportsServing) {
  // grpc.health.v1.Health/Check with an empty HealthCheckRequest (service "" = the whole server).
  // The reply HealthCheckResponse{status: SERVING} encodes as field 1, varint 1: bytes 08 01.
  grpc::GenericStub generic(channel_);
  grpc::ClientContext ctx;  // no token: the health service is open
  grpc::ByteBuffer request, reply;
  grpc::Slice empty;
  request = grpc::ByteBuffer(&empty, 1);
  const grpc::Status status = riser::test_util::GenericUnaryCall(
      generic, &ctx, "/grpc.health.v1.Health/Check", &request, &reply);
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(reply.Dump(&slices).ok());
  std::string bytes;
  for (const auto& sl : slices) bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  EXPECT_EQ(bytes, std::string("\x08\x01", 2));
}

}  // namespace
}  // namespace riser::server
