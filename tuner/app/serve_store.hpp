// The job table of `tuner serve` (docs/service.md): one SQLite file, WAL journal,
// synchronous=FULL (a job acknowledged with 202 survives a power cut), a busy timeout, and
// every write in a BEGIN IMMEDIATE transaction.
//
// States: QUEUED -> RUNNING -> SUCCEEDED | FAILED | CANCELLED (QUEUED -> CANCELLED directly).
// A RUNNING job carries a worker lease (owner, expiry in Unix seconds) renewed by heartbeats;
// claim() hands out QUEUED jobs and RUNNING jobs whose lease expired (their worker died), oldest
// submission first, counting attempts.
//
// Thread safety: every member function may be called from any thread (one connection behind a
// mutex). Several processes may open the same file (SQLite locking, busy timeout).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace SQLite {
class Database;
}

namespace tuner_cli {

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
const char* to_string(JobState s);
/// "QUEUED", ... (exact, upper case); nullopt for anything else.
std::optional<JobState> job_state_from_string(std::string_view s);
inline bool is_terminal(JobState s) {
  return s == JobState::kSucceeded || s == JobState::kFailed || s == JobState::kCancelled;
}

/// One row of the job table. Times are ISO 8601 UTC ("" = not yet).
struct JobRow {
  std::string id;
  std::int64_t seq = 0;  ///< submission order
  std::string name;
  JobState state = JobState::kQueued;
  std::string job_json;  ///< the submitted job (empty in list() rows)
  std::string idempotency_key;
  std::string submitted_utc, started_utc, finished_utc, updated_utc;
  std::string error;  ///< FAILED: what went wrong
  int attempts = 0;   ///< times a worker claimed the job
  bool cancel_requested = false;
  std::string lease_owner;
  double lease_expires = 0.0;  ///< Unix s
  std::string progress_json;   ///< last progress written by the worker ("" = none)
};

/// An Idempotency-Key reused with a different request body.
class IdempotencyConflict : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class JobStore {
 public:
  /// Opens or creates the database file. Throws std::runtime_error naming the file.
  explicit JobStore(const std::string& path, int busy_timeout_ms = 10000);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  struct Submitted {
    JobRow row;
    bool created = false;  ///< false: the idempotency key named an existing job
  };
  /// Inserts a QUEUED job, or returns the job already submitted with `idempotency_key`
  /// (non-empty) when `request_hash` matches; throws IdempotencyConflict when it does not.
  Submitted submit(const std::string& id, const std::string& name, const std::string& job_json,
                   const std::string& idempotency_key, const std::string& request_hash);

  std::optional<JobRow> get(const std::string& id);
  /// Rows without job_json, oldest first; `state` filters; at most `limit` rows.
  std::vector<JobRow> list(std::optional<JobState> state, int limit);
  std::map<JobState, int> counts();

  /// Claims the oldest QUEUED job, or a RUNNING one with an expired lease (cancel requested:
  /// it becomes CANCELLED instead), for `owner` until now + lease_s. A job already claimed
  /// `max_attempts` times (its runs never finished: the server stopped or died during each)
  /// becomes FAILED with that reason instead. nullopt when none.
  std::optional<JobRow> claim(const std::string& owner, double lease_s, int max_attempts);
  struct Heartbeat {
    bool owned = false;  ///< false: the lease was lost (another worker took the job)
    bool cancel_requested = false;
  };
  /// Renews the lease and stores the progress (JSON text).
  Heartbeat heartbeat(const std::string& id, const std::string& owner, double lease_s,
                      const std::string& progress_json);
  /// RUNNING -> `state` (terminal) with error text, if `owner` still holds the lease.
  bool finish(const std::string& id, const std::string& owner, JobState state,
              const std::string& error, const std::string& progress_json);
  /// Gives the lease up (server shutting down): the job stays RUNNING and is claimable now.
  void release(const std::string& id, const std::string& owner);
  /// Expires every lease (the caller knows no other process works on this file). Returns the
  /// number of RUNNING jobs made claimable.
  int expire_all_leases();

  enum class CancelOutcome { kNotFound, kCancelled, kRequested, kAlreadyFinished };
  /// QUEUED -> CANCELLED now; RUNNING -> cancel requested (the worker stops after its batch).
  CancelOutcome cancel(const std::string& id, JobRow* row_after);

 private:
  std::mutex mutex_;
  std::unique_ptr<SQLite::Database> db_;
};

}  // namespace tuner_cli
