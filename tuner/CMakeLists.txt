# tuner (engine): rollout loop, metrics, objectives, evaluators, optimizers (PSO, SSA, NLopt,
# pagmo2), Ceres least-squares fitting. Ceres is confined to src/ceres_*.cpp, pagmo2 to
# src/pagmo_optimizer.cpp.
# (The target itself is declared by tuner_add_layer in the top-level CMakeLists.txt.)
tuner_add_layer(tuner_engine tuner::engine tuner)
if(TUNER_LAYER_HAS_SOURCES_tuner_engine)
  target_link_libraries(tuner_engine PUBLIC tuner::plant tuner::controllers TBB::tbb nlohmann_json::nlohmann_json PRIVATE NLopt::nlopt Ceres::ceres Pagmo::pagmo)
else()
  target_link_libraries(tuner_engine INTERFACE tuner::plant tuner::controllers TBB::tbb NLopt::nlopt Ceres::ceres Pagmo::pagmo nlohmann_json::nlohmann_json)
endif()

# tuner::mpi: rollouts on MPI ranks (tuner/mpi_executor.hpp, docs/mpi.md). Only with
# -DTUNER_WITH_MPI=ON; the engine itself never depends on MPI.
if(TUNER_WITH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)  # the C API only; no deprecated C++ bindings
  find_package(MPI REQUIRED COMPONENTS CXX)
  add_library(tuner_mpi ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_executor.cpp)
  add_library(tuner::mpi ALIAS tuner_mpi)
  target_link_libraries(tuner_mpi PUBLIC tuner::engine PRIVATE MPI::MPI_CXX)
endif()
