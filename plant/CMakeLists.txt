# plant: immutable model, kinematics, Lagrangian dynamics, disturbances, integrators, references.
# (The target itself is declared by tuner_add_layer in the top-level CMakeLists.txt.)
tuner_add_layer(tuner_plant tuner::plant plant)
if(TUNER_LAYER_HAS_SOURCES_tuner_plant)
  target_link_libraries(tuner_plant PUBLIC tuner::common Eigen3::Eigen nlohmann_json::nlohmann_json)
else()
  target_link_libraries(tuner_plant INTERFACE tuner::common Eigen3::Eigen nlohmann_json::nlohmann_json)
endif()
# The hot loops of the dynamics work on 3-vectors and 5x5 factors: GCC's auto-vectorisers
# pair their scalars into 16-byte loads of values just stored one by one, which the store
# buffer cannot forward (a stall of about a dozen cycles each; docs/plant.md, Performance).
set_source_files_properties(src/dynamics.cpp PROPERTIES COMPILE_OPTIONS -fno-tree-vectorize)
add_subdirectory(urdf)
