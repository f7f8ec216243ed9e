# The `tuner` command: composition root wiring plant, controllers, engine, jobs and results.
# The service (`tuner serve`, serve*.cpp) adds SQLite (SQLiteCpp, only in serve_store.cpp) and
# cpp-httplib (Debian ships it compiled: its pkg-config flags must match the library's).
find_package(SQLiteCpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tuner ${APP_SOURCES})
target_link_libraries(tuner PRIVATE tuner::jobs tuner::results tuner::engine tuner::controllers
  tuner::plant CLI11::CLI11 nlohmann_json::nlohmann_json SQLiteCpp PkgConfig::HTTPLIB
  Threads::Threads)
target_compile_definitions(tuner PRIVATE TUNER_VERSION="${PROJECT_VERSION}")
if(TUNER_WITH_MPI)
  target_link_libraries(tuner PRIVATE tuner::mpi)
  target_compile_definitions(tuner PRIVATE TUNER_WITH_MPI=1)
endif()
