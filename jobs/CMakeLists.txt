# jobs: JSON job schema, parsing and validation with precise errors. Runs nothing.
# (The target itself is declared by tuner_add_layer in the top-level CMakeLists.txt.)
tuner_add_layer(tuner_jobs tuner::jobs jobs)
target_link_libraries(tuner_jobs PUBLIC tuner::plant tuner::plant_urdf tuner::controllers tuner::engine
  nlohmann_json::nlohmann_json)
target_compile_definitions(tuner_jobs PRIVATE
  TUNER_SCHEMA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/schema")

# valijson (Debian: libvalijson-dev) is header-only; some versions ship a CMake package.
find_package(valijson CONFIG QUIET)
if(TARGET valijson)
  target_link_libraries(tuner_jobs PRIVATE valijson)
elseif(TARGET ValiJSON::valijson)
  target_link_libraries(tuner_jobs PRIVATE ValiJSON::valijson)
else()
  find_path(VALIJSON_INCLUDE_DIR valijson/validator.hpp REQUIRED)
  target_include_directories(tuner_jobs SYSTEM PRIVATE ${VALIJSON_INCLUDE_DIR})
endif()

# Embed the schema text into the library (jobs::schema_text()); re-configures when it changes.
set(_job_schema ${CMAKE_CURRENT_SOURCE_DIR}/schema/job.schema.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_job_schema})
file(READ ${_job_schema} TUNER_JOB_SCHEMA_TEXT)
string(FIND "${TUNER_JOB_SCHEMA_TEXT}" ")TUNER_JOB_SCHEMA\"" _delimiter_clash)
if(NOT _delimiter_clash EQUAL -1)
  message(FATAL_ERROR "job.schema.json contains the raw-string delimiter )TUNER_JOB_SCHEMA\"")
endif()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/schema_text.cpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/generated/job_schema_text.cpp @ONLY)
target_sources(tuner_jobs PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/job_schema_text.cpp)
