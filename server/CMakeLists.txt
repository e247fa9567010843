# riser_server: the gRPC service (riser.v1.Riser) with health and reflection, on the durable queue
# (riser_store); main.cpp parses flags.
find_package(spdlog CONFIG REQUIRED)
add_library(riser_server
  auth.cpp
  ensemble_plan.cpp
  file_io.cpp
  riser_service.cpp
)
target_include_directories(riser_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_server PUBLIC riser_proto riser_rpc riser_casespec riser_store gRPC::grpc++
                      gRPC::grpc++_reflection OpenSSL::Crypto
                      PRIVATE spdlog::spdlog riser_warnings)

add_executable(riser-server main.cpp)
target_link_libraries(riser-server PRIVATE riser_server riser_rpc CLI11::CLI11 spdlog::spdlog
                      riser_warnings)
