# The `tuner` command: composition root wiring plant, controllers, engine, jobs and results.
file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tuner ${APP_SOURCES})
target_link_libraries(tuner PRIVATE tuner::jobs tuner::results tuner::engine tuner::controllers
  tuner::plant CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(tuner PRIVATE TUNER_VERSION="${PROJECT_VERSION}")
if(TUNER_WITH_MPI)
  target_link_libraries(tuner PRIVATE tuner::mpi)
  target_compile_definitions(tuner PRIVATE TUNER_WITH_MPI=1)
endif()
