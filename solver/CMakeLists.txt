# riser_solver: the LES-DSMC physics. Links neither gRPC, SQLite nor HDF5 (ARCHITECTURE.md).
add_library(riser_solver
  drag_difelice.cpp
)
target_include_directories(riser_solver PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(riser_solver PUBLIC Eigen3::Eigen PRIVATE riser_warnings)
if(OpenMP_CXX_FOUND)
  target_link_libraries(riser_solver PUBLIC OpenMP::OpenMP_CXX)
endif()
include(${CMAKE_CURRENT_LIST_DIR}/gas.cmake)
include(${CMAKE_CURRENT_LIST_DIR}/parcels.cmake)
include(${CMAKE_CURRENT_LIST_DIR}/dsmc.cmake)
