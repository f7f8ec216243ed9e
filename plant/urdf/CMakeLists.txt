# plant_urdf: a plant description from a URDF file, read with urdfdom (Debian liburdfdom-dev).
# Separate from tuner_plant so that the installed runtime library keeps its Eigen and
# nlohmann-json dependencies only; the job loader and the tuner link it.
add_library(tuner_plant_urdf src/urdf.cpp)
add_library(tuner::plant_urdf ALIAS tuner_plant_urdf)
target_include_directories(tuner_plant_urdf PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(tuner_plant_urdf PUBLIC tuner::plant PRIVATE urdfdom::urdfdom_model)
