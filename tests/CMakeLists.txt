include(GoogleTest)
if(TUNER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  # One test executable per layer: tests/<layer>/*_test.cpp.
  foreach(layer plant controllers tuner jobs results)
    file(GLOB LAYER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_test.cpp)
    if(LAYER_TESTS)
      add_executable(test_${layer} ${LAYER_TESTS})
      set(lib tuner::${layer})
      if(layer STREQUAL "tuner")
        set(lib tuner::engine)
      endif()
      target_link_libraries(test_${layer} PRIVATE GTest::gtest_main ${lib}
        nlohmann_json::nlohmann_json)
      if(layer STREQUAL "plant")
        # urdf_test reads the test URDFs with urdfdom directly beside the import.
        target_link_libraries(test_${layer} PRIVATE tuner::plant_urdf urdfdom::urdfdom_model)
      endif()
      if(layer STREQUAL "tuner")
        # pagmo_optimizer_test runs pagmo's algorithms directly beside the ask/tell adapter.
        target_link_libraries(test_${layer} PRIVATE Pagmo::pagmo)
      endif()
      target_compile_definitions(test_${layer} PRIVATE
        TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
      gtest_discover_tests(test_${layer} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
    endif()
  endforeach()
  # libFuzzer target of the job parser/validator: run_fuzz.sh builds it with clang++
  # (-fsanitize=fuzzer,address) in its own tree and fuzzes for ~20 s; exit 77 = skipped
  # (no clang++ / libclang-rt-14-dev).
  add_test(NAME fuzz.job_validate
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${PROJECT_SOURCE_DIR}
            ${CMAKE_BINARY_DIR}/fuzz)
  set_tests_properties(fuzz.job_validate PROPERTIES TIMEOUT 3600 SKIP_RETURN_CODE 77)
  # Whole-program tests (drive build/bin/tuner) live in tests/cli/*.sh.
  file(GLOB CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
  foreach(script ${CLI_TESTS})
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME cli.${name} COMMAND bash ${script} $<TARGET_FILE:tuner> ${PROJECT_SOURCE_DIR})
    # Exit 77 = skipped (e.g. cli.mpi in a build without TUNER_WITH_MPI).
    set_tests_properties(cli.${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  endforeach()
endif()
if(TUNER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
  # bench_engine compares our PSO with pagmo2's (Debian libpagmo-dev, required by the engine)
  # in the same run.
  foreach(src ${BENCHES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE benchmark::benchmark tuner::engine)
    if(name STREQUAL "bench_engine")
      target_link_libraries(${name} PRIVATE Pagmo::pagmo)
      target_compile_definitions(${name} PRIVATE TUNER_HAVE_PAGMO=1)
    endif()
  endforeach()
endif()
