cmake_minimum_required(VERSION 3.25)
# C is enabled because CMake's FindHDF5 needs it (it compiles a C test program).
project(riser VERSION 0.3.0 DESCRIPTION "LES-DSMC simulation service for CFB risers"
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

# Instruction set of the whole build (-march). RISER_ISA=auto (the default) takes the best level of
# the configuring machine's CPU: x86-64-v4 (AVX-512 F/BW/CD/DQ/VL; Intel Xeon since Skylake-SP,
# AMD since Zen 4) where it has it, else x86-64-v3 (AVX2, FMA, BMI2; Intel Core since 2013, AMD
# since 2015), else the x86-64 baseline. x86-64-v3 and x86-64-v4 builds give the same bits
# (docs/determinism.md: the code keeps off the few Eigen packet functions that differ between the
# two), so a fleet may mix them; the x86-64 baseline (SSE2, no FMA in Eigen's packet functions)
# gives other bits. docs/performance.md has the speed of each level. A program of this build stops
# at start-up with a message on a CPU without its level (solver/isa_check.cpp): a build for
# another machine names its level, e.g. -DRISER_ISA=x86-64-v3 to run on every AVX2 machine,
# -DRISER_ISA=x86-64 for any x86-64 CPU.
set(RISER_ISA "auto" CACHE STRING
    "x86-64 instruction-set level of the whole build (-march): auto, x86-64-v4, x86-64-v3, x86-64")
if(RISER_ISA STREQUAL "auto")
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_QUIET ON)
  foreach(level IN ITEMS x86-64-v4 x86-64-v3)
    check_cxx_source_runs("int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"${level}\") ? 0 : 1; }"
                          RISER_HOST_HAS_${level})
    if(RISER_HOST_HAS_${level})
      set(RISER_ISA_LEVEL ${level})
      break()
    endif()
  endforeach()
  if(NOT RISER_ISA_LEVEL)
    set(RISER_ISA_LEVEL x86-64)
  endif()
  message(STATUS "RISER_ISA=auto: this CPU's level is ${RISER_ISA_LEVEL}")
else()
  set(RISER_ISA_LEVEL "${RISER_ISA}")
endif()
if(RISER_ISA_LEVEL)
  add_compile_options(-march=${RISER_ISA_LEVEL})
endif()
# No contraction of a * b + c into one FMA: the packet loops and their scalar fallbacks must round
# alike (docs/determinism.md), whatever the compiler would contract in one and not the other.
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
# GCC before 12.3 warns of the deliberately undefined merge operand inside its own AVX-512
# intrinsics (_mm512_undefined_*), here inlined from Eigen's packet functions: GCC PR 105593, a
# false positive fixed in 12.3; Debian 12 has 12.2. Off for AVX-512 builds with that compiler.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12.3
   AND RISER_ISA_LEVEL MATCHES "x86-64-v4|avx512|native")
  target_compile_options(riser_warnings INTERFACE -Wno-uninitialized -Wno-maybe-uninitialized)
endif()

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

# Every executable of the project checks the CPU for RISER_ISA_LEVEL before anything else runs.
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
