#include "distributed.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <vector>

#if TUNER_WITH_MPI
#include "tuner/mpi_executor.hpp"
#endif

namespace tuner_cli {

namespace {

// Written by the SIGTERM handler with write(2) only (async-signal-safe).
char g_termination_text[4096] = {};
size_t g_termination_length = 0;
extern "C" void on_sigterm(int) {
  if (g_termination_length > 0) {
    ssize_t ignored = ::write(2, g_termination_text, g_termination_length);
    (void)ignored;
  }
  ::_exit(143);
}

std::string what_of(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "unknown error";
  }
}

}  // namespace

#if TUNER_WITH_MPI

struct Distributed::Impl {
  tuner::mpi::Session session{nullptr, nullptr};
  std::vector<tuner::mpi::RankInfo> ranks;
  std::shared_ptr<tuner::mpi::RootExecutor> executor;
};

std::unique_ptr<Distributed> Distributed::start_if_launched() {
  if (!tuner::mpi::launched_by_mpi_launcher()) return nullptr;
  return std::unique_ptr<Distributed>(new Distributed());
}

Distributed::Distributed() : impl_(std::make_unique<Impl>()) {}

Distributed::~Distributed() {
  if (impl_->executor) impl_->executor->shutdown();
}

bool Distributed::is_root() const {
  return impl_->session.rank() == 0;
}

int Distributed::ranks() const {
  return impl_->session.size();
}

bool Distributed::handshake(std::exception_ptr failure, const std::string& job_hash,
                            int threads_used) {
  tuner::mpi::RankInfo mine;
  mine.ready = !failure;
  mine.job_hash = failure ? std::string() : job_hash;
  mine.error = failure ? what_of(failure) : std::string();
  mine.threads_used = threads_used;
  impl_->ranks = tuner::mpi::handshake(impl_->session, mine);
  const auto& all = impl_->ranks;
  std::string problem;
  for (size_t r = 0; r < all.size() && problem.empty(); ++r) {
    if (!all[r].ready)
      problem = "rank " + std::to_string(r) + " could not set up the job: " + all[r].error;
    else if (all[r].job_hash != all.front().job_hash && all.front().ready)
      problem = "rank " + std::to_string(r) + " read a different job (hash " + all[r].job_hash +
                ", rank 0: " + all.front().job_hash +
                "): every rank must read the same job file with the same options";
  }
  if (!is_root()) return problem.empty();
  if (failure) std::rethrow_exception(failure);
  if (!problem.empty()) throw std::runtime_error(problem);
  return true;
}

void Distributed::attach(tuner::Evaluator& evaluator) {
  impl_->executor = std::make_shared<tuner::mpi::RootExecutor>(impl_->session, impl_->ranks);
  evaluator.set_pair_executor(impl_->executor);
}

void Distributed::serve(tuner::Evaluator& evaluator) {
  tuner::mpi::serve(impl_->session, evaluator);
}

double Distributed::idle_fraction() const {
  return impl_->executor ? impl_->executor->idle_fraction() : 0.0;
}

#else  // built without MPI

struct Distributed::Impl {};

std::unique_ptr<Distributed> Distributed::start_if_launched() {
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (size != nullptr && std::atoi(size) > 1)
    throw std::runtime_error(
        "started by an MPI launcher with " + std::string(size) +
        " processes, but this tuner was built without MPI: rebuild with -DTUNER_WITH_MPI=ON, "
        "or run it without mpirun");
  return nullptr;
}

Distributed::Distributed() = default;
Distributed::~Distributed() = default;
bool Distributed::is_root() const {
  return true;
}
int Distributed::ranks() const {
  return 1;
}
bool Distributed::handshake(std::exception_ptr failure, const std::string&, int) {
  if (failure) std::rethrow_exception(failure);
  return true;
}
void Distributed::attach(tuner::Evaluator&) {}
void Distributed::serve(tuner::Evaluator&) {}
double Distributed::idle_fraction() const {
  return 0.0;
}

#endif

void Distributed::set_termination_message(const std::string& text) {
  g_termination_length = std::min(text.size(), sizeof g_termination_text);
  std::memcpy(g_termination_text, text.data(), g_termination_length);
  std::signal(SIGTERM, on_sigterm);
}

}  // namespace tuner_cli
