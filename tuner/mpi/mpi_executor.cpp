#include "tuner/mpi_executor.hpp"

#include <mpi.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <stdexcept>
#include <thread>
#include <type_traits>

namespace tuner::mpi {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

enum Tag : int { kBatch = 1, kWork = 2, kResult = 3, kStop = 4 };
constexpr int kPrefetch = 2;  // work orders a worker holds: one running, one queued
// How often rank 0 looks for results while its own rollouts run (Evaluator::run_pairs' poll).
constexpr auto kPollInterval = std::chrono::microseconds(200);

static_assert(std::is_trivially_copyable_v<Metrics>, "Metrics travels as raw bytes");

// Ranks must run the same build: the wire layout of a result depends on these sizes.
constexpr std::int64_t kLayoutTag = static_cast<std::int64_t>(sizeof(Metrics)) * 1000 +
                                    static_cast<std::int64_t>(sizeof(StopReason));

void check(int code, const char* what) {
  if (code != MPI_SUCCESS) {
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(code, text, &len);
    throw std::runtime_error(std::string("MPI: ") + what + ": " + std::string(text, len));
  }
}

// Sleep with back-off (50 us doubling to 200 us) between polls: never spin a core, and add at
// most ~0.2 ms of latency where a rank waits for a message (docs/mpi.md, latency per batch).
class Backoff {
 public:
  void wait() {
    std::this_thread::sleep_for(std::chrono::microseconds(us_));
    us_ = std::min(us_ * 2, kMaxUs);
  }
  void reset() { us_ = 50; }

 private:
  static constexpr int kMaxUs = 200;
  int us_ = 50;
};

// Polls until a message from `source` with `tag` (MPI_ANY_* allowed) is there.
MPI_Status probe(int source, int tag) {
  Backoff backoff;
  for (;;) {
    int flag = 0;
    MPI_Status st;
    check(MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st), "Iprobe");
    if (flag) return st;
    backoff.wait();
  }
}

std::vector<char> receive(const MPI_Status& st) {
  int count = 0;
  check(MPI_Get_count(&st, MPI_BYTE, &count), "Get_count");
  std::vector<char> buf(static_cast<size_t>(count));
  check(MPI_Recv(buf.data(), count, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE),
        "Recv");
  return buf;
}

void wait_polling(std::vector<MPI_Request>* requests) {
  Backoff backoff;
  for (;;) {
    int done = 0;
    check(MPI_Testall(static_cast<int>(requests->size()), requests->data(), &done,
                      MPI_STATUSES_IGNORE),
          "Testall");
    if (done) break;
    backoff.wait();
  }
  requests->clear();
}

// Byte buffers: plain values and strings appended / read in order.
class Writer {
 public:
  template <typename T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const char* p = reinterpret_cast<const char*>(&v);
    buf_.insert(buf_.end(), p, p + sizeof(T));
  }
  void put_bytes(const void* p, size_t n) {
    buf_.insert(buf_.end(), static_cast<const char*>(p), static_cast<const char*>(p) + n);
  }
  void put_string(const std::string& s) {
    put(static_cast<std::uint32_t>(s.size()));
    put_bytes(s.data(), s.size());
  }
  const std::vector<char>& bytes() const { return buf_; }

 private:
  std::vector<char> buf_;
};

class Reader {
 public:
  explicit Reader(const std::vector<char>& b) : buf_(b) {}
  template <typename T>
  T get() {
    T v;
    get_bytes(&v, sizeof(T));
    return v;
  }
  void get_bytes(void* p, size_t n) {
    if (pos_ + n > buf_.size())
      throw std::runtime_error("MPI: message shorter than its content (protocol mismatch)");
    std::memcpy(p, buf_.data() + pos_, n);
    pos_ += n;
  }
  std::string get_string() {
    const auto n = get<std::uint32_t>();
    std::string s(n, '\0');
    get_bytes(s.data(), n);
    return s;
  }

 private:
  const std::vector<char>& buf_;
  size_t pos_ = 0;
};

void put_result(Writer* w, const RolloutResult& r) {
  w->put(static_cast<std::int32_t>(r.reason));
  w->put(static_cast<std::int32_t>(r.samples));
  w->put(r.stop_time);
  w->put(static_cast<std::int64_t>(r.controller_fallbacks));
  w->put(r.metrics);
  w->put_string(r.message);
}

RolloutResult get_result(Reader* rd) {
  RolloutResult r;
  r.reason = static_cast<StopReason>(rd->get<std::int32_t>());
  r.samples = rd->get<std::int32_t>();
  r.stop_time = rd->get<double>();
  r.controller_fallbacks = static_cast<long>(rd->get<std::int64_t>());
  r.metrics = rd->get<Metrics>();
  r.message = rd->get_string();
  return r;
}

// Pair ranges [k0, k1) of a range [begin, end), `unit` pairs at a time, thread-safe.
class RangeCounter {
 public:
  RangeCounter(int begin, int end) : next_(begin), end_(end) {}
  bool take(int size, int* k0, int* k1) {
    const int start = next_.fetch_add(size);
    if (start >= end_) return false;
    *k0 = start;
    *k1 = std::min(end_, start + size);
    return true;
  }
  /// Pairs not yet taken (a snapshot when other threads take concurrently).
  int remaining() const { return std::max(0, end_ - next_.load()); }

 private:
  std::atomic<int> next_;
  int end_;
};

// Fixed-size start-up record.
struct WireInfo {
  std::int64_t layout = 0;
  std::int32_t ready = 0;
  std::int32_t threads = 0;
  char hash[128] = {};
  char error[1024] = {};
};

}  // namespace

bool launched_by_mpi_launcher() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr;
}

Session::Session(int* argc, char*** argv) {
  int provided = 0;
  check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "Init_thread");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error("MPI: the library does not support MPI_THREAD_FUNNELED");
  }
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Session::~Session() {
  MPI_Finalize();
}

void Session::abort(int code) const {
  std::cerr << std::flush;
  MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);  // MPI_Abort does not return; this satisfies [[noreturn]]
}

std::vector<RankInfo> handshake(const Session& session, const RankInfo& mine) {
  WireInfo w;
  w.layout = kLayoutTag;
  w.ready = mine.ready ? 1 : 0;
  w.threads = mine.threads_used;
  std::strncpy(w.hash, mine.job_hash.c_str(), sizeof w.hash - 1);
  std::strncpy(w.error, mine.error.c_str(), sizeof w.error - 1);
  std::vector<WireInfo> all(static_cast<size_t>(session.size()));
  check(MPI_Allgather(&w, sizeof w, MPI_BYTE, all.data(), sizeof w, MPI_BYTE, MPI_COMM_WORLD),
        "Allgather");
  std::vector<RankInfo> out;
  for (const WireInfo& a : all) {
    RankInfo r;
    r.ready = a.ready != 0;
    r.threads_used = a.threads;
    r.job_hash = std::string(a.hash, strnlen(a.hash, sizeof a.hash));
    r.error = std::string(a.error, strnlen(a.error, sizeof a.error));
    if (a.layout != all.front().layout) {
      r.ready = false;
      r.error = "runs a tuner build with another result layout than rank 0's";
    }
    out.push_back(r);
  }
  return out;
}

struct RootExecutor::Impl {
  const Session* session = nullptr;
  std::vector<int> worker_threads;  // index = rank (0 unused)
  std::int64_t sequence = 0;
  bool stopped = false;
  double busy_s = 0.0, wall_s = 0.0;  // idle_fraction(): sum over ranks, sum over batches
};

RootExecutor::RootExecutor(const Session& session, const std::vector<RankInfo>& ranks)
    : impl_(std::make_unique<Impl>()) {
  if (session.rank() != 0) throw std::logic_error("RootExecutor: only on rank 0");
  if (ranks.size() != static_cast<size_t>(session.size()))
    throw std::invalid_argument("RootExecutor: expected " + std::to_string(session.size()) +
                                " rank infos, got " + std::to_string(ranks.size()));
  impl_->session = &session;
  for (const RankInfo& r : ranks) impl_->worker_threads.push_back(std::max(1, r.threads_used));
}

RootExecutor::~RootExecutor() {
  try {
    shutdown();
  } catch (const std::exception& e) {
    std::cerr << "tuner: " << e.what() << "\n";
  }
}

int RootExecutor::processes() const {
  return impl_->session->size();
}

double RootExecutor::idle_fraction() const {
  if (impl_->wall_s <= 0.0) return 0.0;
  return std::max(0.0, 1.0 - impl_->busy_s / (impl_->session->size() * impl_->wall_s));
}

void RootExecutor::shutdown() {
  if (impl_->stopped) return;
  impl_->stopped = true;
  const char none = 0;
  for (int w = 1; w < impl_->session->size(); ++w)
    check(MPI_Send(&none, 0, MPI_BYTE, w, kStop, MPI_COMM_WORLD), "Send stop");
}

void RootExecutor::execute(Evaluator& ev, const Eigen::MatrixXd& X, PreparedBatch& batch,
                           std::span<RolloutResult> results) {
  if (impl_->stopped) throw std::logic_error("RootExecutor: execute after shutdown");
  const auto t_start = std::chrono::steady_clock::now();
  const int ranks = impl_->session->size();
  const std::int64_t seq = ++impl_->sequence;
  Writer header;
  header.put(seq);
  header.put(batch.run);
  header.put(batch.batch);
  header.put(static_cast<std::int64_t>(X.rows()));
  header.put(static_cast<std::int64_t>(X.cols()));
  header.put_bytes(X.data(), sizeof(double) * static_cast<size_t>(X.size()));
  // The pruning thresholds travel with the batch: a worker prunes its candidates exactly as
  // this process would (0 values when the batch does not prune).
  header.put(static_cast<std::int64_t>(batch.thresholds.size()));
  header.put_bytes(batch.thresholds.data(), sizeof(double) * batch.thresholds.size());
  std::vector<MPI_Request> sends(static_cast<size_t>(ranks - 1));
  for (int w = 1; w < ranks; ++w)
    check(MPI_Isend(header.bytes().data(), static_cast<int>(header.bytes().size()), MPI_BYTE, w,
                    kBatch, MPI_COMM_WORLD, &sends[static_cast<size_t>(w - 1)]),
          "Isend batch");

  RangeCounter counter(0, batch.pairs());
  // Pairs that every thread of every rank (rank 0's included) could run at once.
  int slots = 0;
  for (const int t : impl_->worker_threads) slots += t * batch.unit;
  std::vector<int> outstanding(static_cast<size_t>(ranks), 0);
  int in_flight = 0;
  // One more order for worker w if it may have one. A queued order is work committed to that
  // worker: once fewer pairs than `slots` are left, it could keep the worker busy while every
  // other rank has run out (the end-of-batch tail), so a worker then gets an order only when it
  // has none (it waits for it one message round trip).
  auto send_order = [&](int w) {
    int& held = outstanding[static_cast<size_t>(w)];
    if (held >= kPrefetch || (held > 0 && counter.remaining() < slots)) return false;
    int k0 = 0, k1 = 0;
    if (!counter.take(batch.unit * impl_->worker_threads[static_cast<size_t>(w)], &k0, &k1))
      return false;
    const std::int64_t order[3] = {seq, k0, k1};
    check(MPI_Send(order, sizeof order, MPI_BYTE, w, kWork, MPI_COMM_WORLD), "Send work");
    ++held;
    ++in_flight;
    return true;
  };
  for (int round = 0; round < kPrefetch; ++round)
    for (int w = 1; w < ranks; ++w) send_order(w);

  // Takes every result that has arrived and gives its worker its next order(s); true if any.
  auto take_results = [&] {
    bool any = false;
    for (;;) {
      int flag = 0;
      MPI_Status st;
      check(MPI_Iprobe(MPI_ANY_SOURCE, kResult, MPI_COMM_WORLD, &flag, &st), "Iprobe");
      if (!flag) return any;
      any = true;
      const std::vector<char> buf = receive(st);
      Reader rd(buf);
      const auto got_seq = rd.get<std::int64_t>();
      const auto k0 = rd.get<std::int64_t>(), k1 = rd.get<std::int64_t>();
      if (got_seq != seq || k0 < 0 || k1 > batch.pairs() || k0 > k1)
        throw std::runtime_error("MPI: rank " + std::to_string(st.MPI_SOURCE) +
                                 " answered an order it was not given (protocol mismatch)");
      impl_->busy_s += rd.get<double>();  // the worker's time running this order
      for (std::int64_t k = k0; k < k1; ++k) results[static_cast<size_t>(k)] = get_result(&rd);
      if (batch.prunes())  // the costs of the range's (whole) candidates
        for (std::int64_t i = k0 / batch.scenarios; i < k1 / batch.scenarios; ++i)
          batch.costs[static_cast<size_t>(i)] = rd.get<double>();
      --outstanding[static_cast<size_t>(st.MPI_SOURCE)];
      --in_flight;
      while (send_order(st.MPI_SOURCE)) {
      }
    }
  };

  // Rank 0's own pairs run on this thread (and the Evaluator's other threads), which answers
  // the workers from inside its rollouts: run_pairs calls `poll` on this thread only, between
  // pairs and every few samples; it looks at MPI at most every kPollInterval. No thread is
  // started for the messages, so nothing wakes up beside the rollouts, and every MPI call stays
  // on this thread (MPI_THREAD_FUNNELED).
  std::exception_ptr poll_error;
  std::atomic<bool> failed{false};
  auto last_poll = std::chrono::steady_clock::now();
  auto poll = [&] {
    if (in_flight == 0 || failed.load(std::memory_order_relaxed)) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_poll < kPollInterval) return;
    last_poll = now;
    try {
      take_results();
    } catch (...) {
      poll_error = std::current_exception();
      failed.store(true);  // rank 0's threads take no more pairs
    }
  };
  const auto t_own = std::chrono::steady_clock::now();
  ev.run_pairs(
      batch, [&](int* k0, int* k1) { return !failed.load() && counter.take(batch.unit, k0, k1); },
      results, poll);
  impl_->busy_s += seconds_since(t_own);
  if (poll_error) std::rethrow_exception(poll_error);

  // Rank 0's pairs are done: wait for the workers' last results.
  Backoff backoff;
  while (in_flight > 0) {
    if (take_results())
      backoff.reset();
    else
      backoff.wait();
  }
  wait_polling(&sends);
  impl_->wall_s += seconds_since(t_start);
}

void serve(const Session& session, Evaluator& ev) {
  PreparedBatch batch;
  std::int64_t seq = -1;
  std::vector<RolloutResult> results;
  Eigen::MatrixXd X;
  for (;;) {
    const MPI_Status st = probe(0, MPI_ANY_TAG);
    const std::vector<char> buf = receive(st);
    if (st.MPI_TAG == kStop) return;
    Reader rd(buf);
    try {
      if (st.MPI_TAG == kBatch) {
        seq = rd.get<std::int64_t>();
        const auto run = rd.get<std::uint64_t>(), index = rd.get<std::uint64_t>();
        const auto rows = rd.get<std::int64_t>(), cols = rd.get<std::int64_t>();
        X.resize(rows, cols);
        rd.get_bytes(X.data(), sizeof(double) * static_cast<size_t>(X.size()));
        const auto nt = rd.get<std::int64_t>();
        if (nt != 0 && nt != cols) throw std::runtime_error("batch with a wrong threshold count");
        Eigen::VectorXd thresholds(nt);
        rd.get_bytes(thresholds.data(), sizeof(double) * static_cast<size_t>(nt));
        batch = ev.prepare_batch(X, run, index, nt > 0 ? &thresholds : nullptr);
        results.assign(static_cast<size_t>(batch.pairs()), RolloutResult{});
      } else if (st.MPI_TAG == kWork) {
        const auto got_seq = rd.get<std::int64_t>();
        const auto k0 = rd.get<std::int64_t>(), k1 = rd.get<std::int64_t>();
        if (got_seq != seq || k0 < 0 || k1 > batch.pairs() || k0 > k1 ||
            (batch.prunes() && (k0 % batch.scenarios != 0 || k1 % batch.scenarios != 0)))
          throw std::runtime_error("work order for a batch this rank does not hold");
        RangeCounter counter(static_cast<int>(k0), static_cast<int>(k1));
        const auto t0 = std::chrono::steady_clock::now();
        ev.run_pairs(
            batch, [&](int* a, int* b) { return counter.take(batch.unit, a, b); }, results);
        Writer w;
        w.put(seq);
        w.put(k0);
        w.put(k1);
        w.put(seconds_since(t0));
        for (std::int64_t k = k0; k < k1; ++k) put_result(&w, results[static_cast<size_t>(k)]);
        if (batch.prunes())
          for (std::int64_t i = k0 / batch.scenarios; i < k1 / batch.scenarios; ++i)
            w.put(batch.costs[static_cast<size_t>(i)]);
        check(MPI_Send(w.bytes().data(), static_cast<int>(w.bytes().size()), MPI_BYTE, 0, kResult,
                       MPI_COMM_WORLD),
              "Send result");
      } else {
        throw std::runtime_error("unknown message tag " + std::to_string(st.MPI_TAG));
      }
    } catch (const std::exception& e) {
      std::cerr << "tuner (rank " << session.rank() << "): error: " << e.what() << "\n";
      session.abort(1);
    }
  }
}

}  // namespace tuner::mpi
