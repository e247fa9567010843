cmake_minimum_required(VERSION 3.25)
# C is enabled because CMake's FindHDF5 needs it (BUILD-NOTES.md).
project(riser VERSION 0.2.0 DESCRIPTION "LES-DSMC simulation service for CFB risers"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RISER_WITH_SERVICE "Build the protobuf/gRPC parts: case files, CLI, worker, server" ON)
option(RISER_BUILD_TESTS "Build the GoogleTest suites" ON)
option(RISER_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(RISER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RISER_WERROR "Treat warnings as errors" OFF)

# Instruction set of the whole build (-march). The bits of a run depend on it, as on the compiler:
# workers that must agree to the bit run builds of the same RISER_ISA. x86-64-v3 (AVX2, FMA, BMI2;
# Intel Core since 2013, AMD since 2015; the baseline of RHEL 10) is about 10% faster than the
# x86-64 baseline at 1e5 parcels (docs/riser.md). A program of this build stops at start-up with a
# message on a CPU without it (solver/isa_check.cpp). -DRISER_ISA=x86-64 builds for any x86-64 CPU.
set(RISER_ISA "x86-64-v3" CACHE STRING "x86-64 instruction-set level of the whole build (-march)")
if(RISER_ISA)
  add_compile_options(-march=${RISER_ISA})
endif()
# No contraction of a * b + c into one FMA: the packet loops and their scalar fallbacks must round
# alike (docs/riser.md, fourth pass), whatever the compiler would contract in one and not the other.
add_compile_options(-ffp-contract=off)
# riser never traps on floating-point exceptions (non-finite states are tested for and reported).
# Without the assumption that a comparison may trap, GCC if-converts the selects of the packet
# loops (e.g. the interior test of the push's gathers) and vectorises them. It changes no value:
# the value-changing relaxations (-fassociative-math, -ffinite-math-only, ...) stay off.
add_compile_options(-fno-trapping-math)
# Nor does it read errno after a math function: without -fno-math-errno every std::sqrt carries a
# branch to the libm call that sets errno for a negative argument, which keeps loops such as the
# spin decay from vectorising. The square root is correctly rounded either way.
add_compile_options(-fno-math-errno)

# Warnings as an interface target, linked PRIVATE so they never leak into consumers' flags.
add_library(riser_warnings INTERFACE)
target_compile_options(riser_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${RISER_WERROR}>:-Werror>)

if(RISER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP)
find_package(SQLite3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)

add_subdirectory(solver)
add_subdirectory(analysis)
add_subdirectory(store)

if(RISER_WITH_SERVICE)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(OpenSSL REQUIRED)
  add_subdirectory(proto)
  add_subdirectory(casespec)
  add_subdirectory(rpc)
  add_subdirectory(client)
  add_subdirectory(worker)
  add_subdirectory(server)
endif()

if(RISER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

if(RISER_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Every executable of the project checks the CPU for RISER_ISA before anything else runs.
function(riser_link_isa_check dir)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "EXECUTABLE")
      target_link_libraries(${t} PRIVATE riser_isa_check)
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(d IN LISTS subdirs)
    riser_link_isa_check(${d})
  endforeach()
endfunction()
riser_link_isa_check(${PROJECT_SOURCE_DIR})
