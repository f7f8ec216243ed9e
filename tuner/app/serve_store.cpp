// The only translation unit that talks to SQLite (SQLiteCpp).
#include "serve_store.hpp"

#include <SQLiteCpp/SQLiteCpp.h>
#include <SQLiteCpp/VariadicBind.h>

#include <chrono>

#include "results/files.hpp"

namespace tuner_cli {
namespace {

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

constexpr const char* kColumns =
    "id, seq, name, state, job_json, idempotency_key, submitted_utc, started_utc, finished_utc, "
    "updated_utc, error, attempts, cancel_requested, lease_owner, lease_expires, progress_json";
constexpr const char* kListColumns =
    "id, seq, name, state, '', idempotency_key, submitted_utc, started_utc, finished_utc, "
    "updated_utc, error, attempts, cancel_requested, lease_owner, lease_expires, progress_json";

JobRow row_from(SQLite::Statement& q) {
  JobRow r;
  r.id = q.getColumn(0).getString();
  r.seq = q.getColumn(1).getInt64();
  r.name = q.getColumn(2).getString();
  r.state = job_state_from_string(q.getColumn(3).getString()).value_or(JobState::kFailed);
  r.job_json = q.getColumn(4).getString();
  r.idempotency_key = q.getColumn(5).getString();
  r.submitted_utc = q.getColumn(6).getString();
  r.started_utc = q.getColumn(7).getString();
  r.finished_utc = q.getColumn(8).getString();
  r.updated_utc = q.getColumn(9).getString();
  r.error = q.getColumn(10).getString();
  r.attempts = q.getColumn(11).getInt();
  r.cancel_requested = q.getColumn(12).getInt() != 0;
  r.lease_owner = q.getColumn(13).getString();
  r.lease_expires = q.getColumn(14).getDouble();
  r.progress_json = q.getColumn(15).getString();
  return r;
}

// Runs one statement with its parameters bound in order; returns the rows changed.
template <typename... Args>
int run(SQLite::Database& db, const char* sql, const Args&... args) {
  SQLite::Statement q(db, sql);
  SQLite::bind(q, args...);
  return q.exec();
}

std::optional<JobRow> select_one(SQLite::Database& db, const std::string& id) {
  SQLite::Statement q(db, std::string("SELECT ") + kColumns + " FROM jobs WHERE id = ?");
  q.bind(1, id);
  if (!q.executeStep()) return std::nullopt;
  return row_from(q);
}

}  // namespace

const char* to_string(JobState s) {
  switch (s) {
    case JobState::kQueued:
      return "QUEUED";
    case JobState::kRunning:
      return "RUNNING";
    case JobState::kSucceeded:
      return "SUCCEEDED";
    case JobState::kFailed:
      return "FAILED";
    case JobState::kCancelled:
      return "CANCELLED";
  }
  return "FAILED";
}

std::optional<JobState> job_state_from_string(std::string_view s) {
  for (JobState st : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded,
                      JobState::kFailed, JobState::kCancelled})
    if (s == to_string(st)) return st;
  return std::nullopt;
}

JobStore::JobStore(const std::string& path, int busy_timeout_ms) {
  try {
    db_ = std::make_unique<SQLite::Database>(
        path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE | SQLite::OPEN_FULLMUTEX,
        busy_timeout_ms);
    db_->exec("PRAGMA journal_mode = WAL");
    db_->exec("PRAGMA synchronous = FULL");
    db_->exec("PRAGMA foreign_keys = ON");
    SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    db_->exec(
        "CREATE TABLE IF NOT EXISTS jobs ("
        " seq INTEGER PRIMARY KEY AUTOINCREMENT,"
        " id TEXT NOT NULL UNIQUE,"
        " name TEXT NOT NULL,"
        " state TEXT NOT NULL CHECK (state IN "
        "   ('QUEUED','RUNNING','SUCCEEDED','FAILED','CANCELLED')),"
        " job_json TEXT NOT NULL,"
        " idempotency_key TEXT NOT NULL DEFAULT '',"
        " request_hash TEXT NOT NULL DEFAULT '',"
        " submitted_utc TEXT NOT NULL,"
        " started_utc TEXT NOT NULL DEFAULT '',"
        " finished_utc TEXT NOT NULL DEFAULT '',"
        " updated_utc TEXT NOT NULL,"
        " error TEXT NOT NULL DEFAULT '',"
        " attempts INTEGER NOT NULL DEFAULT 0,"
        " cancel_requested INTEGER NOT NULL DEFAULT 0,"
        " lease_owner TEXT NOT NULL DEFAULT '',"
        " lease_expires REAL NOT NULL DEFAULT 0,"
        " progress_json TEXT NOT NULL DEFAULT '')");
    db_->exec(
        "CREATE UNIQUE INDEX IF NOT EXISTS jobs_idempotency ON jobs(idempotency_key) "
        "WHERE idempotency_key <> ''");
    db_->exec("CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, seq)");
    t.commit();
  } catch (const SQLite::Exception& e) {
    throw std::runtime_error("job database " + path + ": " + e.what());
  }
}

JobStore::~JobStore() = default;

JobStore::Submitted JobStore::submit(const std::string& id, const std::string& name,
                                     const std::string& job_json, const std::string& key,
                                     const std::string& request_hash) {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  if (!key.empty()) {
    SQLite::Statement q(*db_, "SELECT id, request_hash FROM jobs WHERE idempotency_key = ?");
    q.bind(1, key);
    if (q.executeStep()) {
      const std::string existing = q.getColumn(0).getString();
      if (q.getColumn(1).getString() != request_hash)
        throw IdempotencyConflict("Idempotency-Key \"" + key + "\" was used for job " + existing +
                                  " with a different body");
      Submitted s{*select_one(*db_, existing), false};
      t.commit();
      return s;
    }
  }
  const std::string now = results::utc_now_iso8601();
  run(*db_,
      "INSERT INTO jobs (id, name, state, job_json, idempotency_key, "
      "request_hash, submitted_utc, updated_utc) VALUES (?, ?, 'QUEUED', ?, ?, "
      "?, ?, ?)",
      id, name, job_json, key, request_hash, now, now);
  Submitted s{*select_one(*db_, id), true};
  t.commit();
  return s;
}

std::optional<JobRow> JobStore::get(const std::string& id) {
  std::lock_guard<std::mutex> lock(mutex_);
  return select_one(*db_, id);
}

std::vector<JobRow> JobStore::list(std::optional<JobState> state, int limit) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::string sql = std::string("SELECT ") + kListColumns + " FROM jobs";
  if (state) sql += " WHERE state = ?";
  sql += " ORDER BY seq LIMIT ?";
  SQLite::Statement q(*db_, sql);
  int i = 1;
  if (state) q.bind(i++, to_string(*state));
  q.bind(i, limit);
  std::vector<JobRow> rows;
  while (q.executeStep()) rows.push_back(row_from(q));
  return rows;
}

std::map<JobState, int> JobStore::counts() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<JobState, int> out;
  SQLite::Statement q(*db_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
  while (q.executeStep())
    if (auto s = job_state_from_string(q.getColumn(0).getString()))
      out[*s] = q.getColumn(1).getInt();
  return out;
}

std::optional<JobRow> JobStore::claim(const std::string& owner, double lease_s, int max_attempts) {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  const double now = unix_now();
  const std::string now_utc = results::utc_now_iso8601();
  {  // A cancelled job whose worker died is not run again.
    run(*db_,
        "UPDATE jobs SET state = 'CANCELLED', finished_utc = ?, updated_utc = ?, "
        "lease_owner = '' WHERE state = 'RUNNING' AND cancel_requested = 1 AND "
        "lease_expires < ?",
        now_utc, now_utc, now);
  }
  SQLite::Statement q(*db_,
                      "SELECT id, attempts FROM jobs WHERE state = 'QUEUED' OR (state = "
                      "'RUNNING' AND lease_expires < ?) ORDER BY seq LIMIT 1");
  std::string id;
  for (;;) {
    q.bind(1, now);
    if (!q.executeStep()) {
      t.commit();
      return std::nullopt;
    }
    id = q.getColumn(0).getString();
    const int attempts = q.getColumn(1).getInt();
    q.reset();
    if (attempts < max_attempts) break;
    // Started max_attempts times and never finished: a job that takes the server down would
    // otherwise be picked up again at every restart.
    run(*db_,
        "UPDATE jobs SET state = 'FAILED', error = ?, finished_utc = ?, updated_utc = ?, "
        "lease_owner = '' WHERE id = ?",
        "started " + std::to_string(attempts) +
            " times without finishing (the server stopped or died during each run); not "
            "started again (tuner serve --max-attempts)",
        now_utc, now_utc, id);
  }
  q.reset();
  run(*db_,
      "UPDATE jobs SET state = 'RUNNING', lease_owner = ?, lease_expires = ?, "
      "attempts = attempts + 1, updated_utc = ?, started_utc = CASE WHEN "
      "started_utc = '' THEN ? ELSE started_utc END WHERE id = ?",
      owner, now + lease_s, now_utc, now_utc, id);
  std::optional<JobRow> row = select_one(*db_, id);
  t.commit();
  return row;
}

JobStore::Heartbeat JobStore::heartbeat(const std::string& id, const std::string& owner,
                                        double lease_s, const std::string& progress_json) {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  Heartbeat hb;
  hb.owned = run(*db_,
                 "UPDATE jobs SET lease_expires = ?, progress_json = ?, updated_utc = ? "
                 "WHERE id = ? AND state = 'RUNNING' AND lease_owner = ?",
                 unix_now() + lease_s, progress_json, results::utc_now_iso8601(), id, owner) == 1;
  if (hb.owned) {
    SQLite::Statement q(*db_, "SELECT cancel_requested FROM jobs WHERE id = ?");
    q.bind(1, id);
    hb.cancel_requested = q.executeStep() && q.getColumn(0).getInt() != 0;
  }
  t.commit();
  return hb;
}

bool JobStore::finish(const std::string& id, const std::string& owner, JobState state,
                      const std::string& error, const std::string& progress_json) {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  const std::string now = results::utc_now_iso8601();
  const bool ok =
      run(*db_,
          "UPDATE jobs SET state = ?, error = ?, finished_utc = ?, updated_utc = ?, "
          "lease_owner = '', lease_expires = 0, progress_json = CASE WHEN ? = '' "
          "THEN progress_json ELSE ? END WHERE id = ? AND state = 'RUNNING' AND "
          "lease_owner = ?",
          to_string(state), error, now, now, progress_json, progress_json, id, owner) == 1;
  t.commit();
  return ok;
}

void JobStore::release(const std::string& id, const std::string& owner) {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  run(*db_,
      "UPDATE jobs SET lease_expires = 0, updated_utc = ? WHERE id = ? AND "
      "state = 'RUNNING' AND lease_owner = ?",
      results::utc_now_iso8601(), id, owner);
  t.commit();
}

int JobStore::expire_all_leases() {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  const int n = db_->exec("UPDATE jobs SET lease_expires = 0 WHERE state = 'RUNNING'");
  t.commit();
  return n;
}

JobStore::CancelOutcome JobStore::cancel(const std::string& id, JobRow* row_after) {
  std::lock_guard<std::mutex> lock(mutex_);
  SQLite::Transaction t(*db_, SQLite::TransactionBehavior::IMMEDIATE);
  std::optional<JobRow> row = select_one(*db_, id);
  if (!row) return CancelOutcome::kNotFound;
  CancelOutcome out = CancelOutcome::kAlreadyFinished;
  const std::string now = results::utc_now_iso8601();
  if (row->state == JobState::kQueued) {
    run(*db_,
        "UPDATE jobs SET state = 'CANCELLED', cancel_requested = 1, "
        "finished_utc = ?, updated_utc = ? WHERE id = ?",
        now, now, id);
    out = CancelOutcome::kCancelled;
  } else if (row->state == JobState::kRunning) {
    run(*db_, "UPDATE jobs SET cancel_requested = 1, updated_utc = ? WHERE id = ?", now, id);
    out = CancelOutcome::kRequested;
  }
  if (row_after) *row_after = *select_one(*db_, id);
  t.commit();
  return out;
}

}  // namespace tuner_cli
