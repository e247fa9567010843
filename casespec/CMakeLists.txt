# riser_casespec: reading, overriding, validating and translating riser.v1.Case.
add_library(riser_casespec
  case_file.cpp
  derived.cpp
  run_seed.cpp
  submodels.cpp
  translate.cpp
  validate.cpp
)
target_include_directories(riser_casespec PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_casespec PUBLIC riser_proto riser_solver PRIVATE OpenSSL::Crypto riser_warnings)
