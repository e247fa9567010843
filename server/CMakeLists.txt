# riser_server: the gRPC service (riser.v1.Riser) with health and reflection; main.cpp parses flags.
add_library(riser_server
  riser_service.cpp
)
target_include_directories(riser_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_server PUBLIC riser_proto riser_casespec gRPC::grpc++
                      gRPC::grpc++_reflection PRIVATE riser_warnings)

add_executable(riser-server main.cpp)
target_link_libraries(riser-server PRIVATE riser_server CLI11::CLI11 riser_warnings)
