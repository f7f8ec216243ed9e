// Loads a gains.json and steps the tuned controller for one second on the plant the gains were
// tuned on (the file carries it), holding the start pose; prints the last torque command (N m,
// one value per input). Usage: consumer gains.json
#include <cstdio>

#include "controllers/runtime.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer gains.json\n");
    return 2;
  }
  controllers::RuntimeController rt = controllers::RuntimeController::from_file(argv[1]);
  const plant::Model& nominal = rt.controller().nominal_model();
  controllers::Measurement x = controllers::Measurement::zeros(nominal);
  controllers::Reference r = controllers::Reference::zeros(nominal);
  rt.reset(x);
  plant::VecV tau;
  for (int k = 0; k < 1000; ++k) {
    x.t = k * rt.control_period();
    tau = rt.step(x, r);
  }
  for (int i = 0; i < tau.size(); ++i) std::printf("%s%.6g", i ? " " : "", tau(i));
  std::printf("\n");
  return 0;
}
