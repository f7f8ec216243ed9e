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
# pagmo2 (Debian libpagmo-dev, with Boost.Serialization): the engine's CMA-ES, xNES, SADE and
# generational PSO (tuner/src/pagmo_optimizer.cpp only).
find_package(Pagmo REQUIRED)
# urdfdom (Debian liburdfdom-dev): the plant's URDF import (plant/src/urdf.cpp only).
find_package(urdfdom REQUIRED)

# Shared helpers used by every layer (random streams). Header-only.
add_library(tuner_common INTERFACE)
add_library(tuner::common ALIAS tuner_common)
target_include_directories(tuner_common INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/common/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(tuner_common INTERFACE Eigen3::Eigen)

# One library target per top-level folder; sources are <folder>/src/*.cpp, public headers
# <folder>/include/<folder>/*.hpp. A layer with no sources yet is a header-only INTERFACE target.
function(tuner_add_layer target alias folder)
  file(GLOB _src CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/src/*.cpp)
  if(_src)
    add_library(${target} ${_src})
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/${folder}/include> $<INSTALL_INTERFACE:include>)
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE
      $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/${folder}/include> $<INSTALL_INTERFACE:include>)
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

# Installation (`cmake --install build [--prefix P]`): the `tuner` command, and the runtime
# library as the CMake package gain_tuner (target gain_tuner::runtime) and the pkg-config
# module gain_tuner_runtime: the plant and controllers layers, which need Eigen and
# nlohmann-json only (not Ceres, NLopt, TBB, CLI11, cpp-httplib or GoogleTest).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
add_library(gain_tuner_runtime INTERFACE)
target_link_libraries(gain_tuner_runtime INTERFACE tuner_controllers tuner_plant tuner_common)
set_target_properties(tuner_common PROPERTIES EXPORT_NAME common)
set_target_properties(tuner_plant PROPERTIES EXPORT_NAME plant)
set_target_properties(tuner_controllers PROPERTIES EXPORT_NAME controllers)
set_target_properties(gain_tuner_runtime PROPERTIES EXPORT_NAME runtime)
install(TARGETS tuner_common tuner_plant tuner_controllers gain_tuner_runtime
        EXPORT gain_tunerTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY common/include/ plant/include/ controllers/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS tuner RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT gain_tunerTargets NAMESPACE gain_tuner::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gain_tuner)
configure_package_config_file(cmake/gain_tunerConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/gain_tunerConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gain_tuner)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/gain_tunerConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gain_tunerConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/gain_tunerConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gain_tuner)
# The .pc file locates the prefix from its own folder, so that --prefix at install time holds.
file(RELATIVE_PATH TUNER_PC_UP /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
configure_file(cmake/gain_tuner_runtime.pc.in ${CMAKE_CURRENT_BINARY_DIR}/gain_tuner_runtime.pc
               @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gain_tuner_runtime.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/gain_tuner)

if(TUNER_BUILD_TESTS OR TUNER_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
