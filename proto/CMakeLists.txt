# riser_proto: C++ code generated from riser/v1/*.proto (messages, and the gRPC service classes).
set(RISER_PROTO_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/riser/v1/case.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/riser/v1/service.proto
)
add_library(riser_proto ${RISER_PROTO_FILES})
target_link_libraries(riser_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(riser_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET riser_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
get_target_property(RISER_GRPC_PLUGIN gRPC::grpc_cpp_plugin LOCATION)
protobuf_generate(TARGET riser_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=${RISER_GRPC_PLUGIN}"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
