cmake_minimum_required(VERSION 3.25)
project(gain_tuner VERSION 0.1.0 LANGUAGES CXX)

option(TUNER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TUNER_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(TUNER_WITH_MPI "Distribute rollouts over MPI ranks" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Determinism: no -ffast-math, no FMA contraction differences between TUs.
# -Wno-restrict: GCC 12 reports false positives inside std::string concatenation (GCC PR 105329).
add_compile_options(-Wall -Wextra -Wno-restrict -ffp-contract=off -fno-math-errno)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(Ceres REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)

# Shared helpers used by every layer (random streams). Header-only.
add_library(tuner_common INTERFACE)
add_library(tuner::common ALIAS tuner_common)
target_include_directories(tuner_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common/include)
target_link_libraries(tuner_common INTERFACE Eigen3::Eigen)

# One library target per top-level folder; sources are <folder>/src/*.cpp, public headers
# <folder>/include/<folder>/*.hpp. A layer with no sources yet is a header-only INTERFACE target.
function(tuner_add_layer target alias folder)
  file(GLOB _src CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/src/*.cpp)
  if(_src)
    add_library(${target} ${_src})
    target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/${folder}/include)
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${PROJECT_SOURCE_DIR}/${folder}/include)
  endif()
  add_library(${alias} ALIAS ${target})
  set(TUNER_LAYER_HAS_SOURCES_${target} ${_src} PARENT_SCOPE)
endfunction()

add_subdirectory(plant)
add_subdirectory(controllers)
add_subdirectory(tuner)
add_subdirectory(jobs)
add_subdirectory(results)
add_subdirectory(tuner/app)

if(TUNER_BUILD_TESTS OR TUNER_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
