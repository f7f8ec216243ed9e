# controllers: controller interface and parameter descriptions, fractional operators, FOSMC,
# RBF network, baselines, runtime gain loading. Knows the plant's model interface only.
# (The target itself is declared by tuner_add_layer in the top-level CMakeLists.txt.)
tuner_add_layer(tuner_controllers tuner::controllers controllers)
if(TUNER_LAYER_HAS_SOURCES_tuner_controllers)
  target_link_libraries(tuner_controllers PUBLIC tuner::plant nlohmann_json::nlohmann_json)
else()
  target_link_libraries(tuner_controllers INTERFACE tuner::plant nlohmann_json::nlohmann_json)
endif()
