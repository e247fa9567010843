# riser_rpc: what the server, the workers and the CLI share about talking gRPC: token files, and
# (client side) channels with bearer-token call credentials and optional TLS, status-to-exit-code
# mapping, and file streams verified by size and SHA-256.
add_library(riser_rpc
  channel.cpp
  file_transfer.cpp
  token_file.cpp
)
target_include_directories(riser_rpc PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_rpc PUBLIC riser_proto gRPC::grpc++ PRIVATE OpenSSL::Crypto
                      riser_warnings)
