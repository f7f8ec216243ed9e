// `tuner serve --db FILE [--data DIR] [--host H] [--port P] [--workers N] [--token T]`: HTTP job
// service. HTTP threads only validate, read and write the store; worker threads run the jobs;
// a heartbeat thread renews leases, publishes progress and forwards cancellations.
#include "serve.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

#include "campaign_runner.hpp"
#include "cli_common.hpp"
#include "common/hash.hpp"
#include "jobs/validate.hpp"
#include "results/export.hpp"
#include "results/files.hpp"
#include "serve_http.hpp"
#include "serve_store.hpp"

// Last: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>
#undef _res

namespace tuner_cli {

namespace fs = std::filesystem;
using nlohmann::json;

bool is_loopback_host(const std::string& host) {
  if (host == "localhost") return true;
  in_addr v4{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  return ::inet_pton(AF_INET6, host.c_str(), &v6) == 1 && IN6_IS_ADDR_LOOPBACK(&v6);
}

namespace {

// A job sent over HTTP may name a URDF file only as a relative path without "..": the service
// reads robot descriptions below its working directory, not any file its user can read.
void refuse_urdf_outside_working_directory(const json& job) {
  const json::json_pointer ptr("/plant/urdf/file");
  if (!job.is_object() || !job.contains(ptr) || !job[ptr].is_string()) return;
  const std::string path = job[ptr].get<std::string>();
  if (path.empty() || !jobs::is_path_below(path))
    throw jobs::JobError("request body",
                         {{"/plant/urdf/file",
                           "the service reads URDF files below its working directory only: "
                           "give a relative path without \"..\", got " +
                               json(path).dump()}});
}

std::string random_hex(int bytes) {
  static std::mutex mu;
  static std::random_device rd;
  std::lock_guard<std::mutex> lock(mu);
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (int i = 0; i < bytes; ++i) {
    const unsigned v = rd() & 0xffu;
    s += digits[v >> 4];
    s += digits[v & 15u];
  }
  return s;
}

// Constant-time comparison of the bearer token.
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i) diff |= a[i] ^ (i < b.size() ? b[i] : 0);
  return diff == 0;
}

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  // A request may carry bytes that are not UTF-8 (an id "%ff" echoed in the error): they are
  // replaced by U+FFFD, so every body is valid UTF-8 JSON.
  res.set_content(body.dump(2, ' ', false, json::error_handler_t::replace) + "\n",
                  "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message,
                json extra = json::object()) {
  extra["error"] = message;
  send_json(res, status, extra);
}

// The server's caps on what a job may use (--max-job-memory, --max-job-steps).
JobOverrides server_caps(const ServeOptions& o) {
  JobOverrides over;
  over.max_memory_mib = o.max_job_memory_mib;
  over.max_plant_steps = o.max_job_plant_steps;
  return over;
}

json issues_json(const std::vector<jobs::JobIssue>& issues) {
  json a = json::array();
  for (const auto& i : issues)
    a.push_back({{"pointer", i.pointer},
                 {"message", i.message},
                 {"line", (i.pointer.empty() ? "(document)" : i.pointer) + ": " + i.message}});
  return a;
}

const std::regex kIdPattern("^[0-9a-f]{32}$");

// A job a worker of this process is running.
struct ActiveJob {
  std::string id, owner;
  std::atomic<bool> stop{false};
  std::atomic<bool> cancel{false};
  std::atomic<bool> lease_lost{false};
  std::mutex mu;
  json progress;  // guarded by mu
};

class Service {
 public:
  const ServeOptions& options() const { return opt_; }
  Service(const ServeOptions& o, fs::path data_dir)
      : opt_(o), store_(o.db_path), data_dir_(std::move(data_dir)) {
    char host[256] = "unknown";
    ::gethostname(host, sizeof host - 1);
    owner_prefix_ = std::string(host) + ":" + std::to_string(::getpid()) + ":" + random_hex(4);
  }

  JobStore& store() { return store_; }
  fs::path job_folder(const std::string& id) const { return data_dir_ / "jobs" / id; }

  void start_workers() {
    for (int k = 0; k < opt_.workers; ++k)
      workers_.emplace_back([this, k] { worker_loop(owner_prefix_ + ":w" + std::to_string(k)); });
    heartbeat_ = std::thread([this] { heartbeat_loop(); });
  }

  void wake_workers() { work_cv_.notify_all(); }

  // Stops every running job after its current batch (their checkpoints stay) and joins.
  void shutdown() {
    shutting_down_ = true;
    {
      std::lock_guard<std::mutex> lock(active_mu_);
      for (auto& [id, a] : active_) a->stop = true;
    }
    work_cv_.notify_all();
    heartbeat_cv_.notify_all();
    for (auto& t : workers_) t.join();
    if (heartbeat_.joinable()) heartbeat_.join();
  }

  // Live progress of a job running here, or null.
  json live_progress(const std::string& id) {
    std::shared_ptr<ActiveJob> a = find_active(id);
    if (!a) return nullptr;
    std::lock_guard<std::mutex> lock(a->mu);
    return a->progress;
  }

  void request_stop(const std::string& id) {
    if (std::shared_ptr<ActiveJob> a = find_active(id)) {
      a->cancel = true;
      a->stop = true;
    }
  }

  int workers() const { return opt_.workers; }

 private:
  std::shared_ptr<ActiveJob> find_active(const std::string& id) {
    std::lock_guard<std::mutex> lock(active_mu_);
    auto it = active_.find(id);
    return it == active_.end() ? nullptr : it->second;
  }

  void worker_loop(const std::string& owner) {
    while (!shutting_down_) {
      std::optional<JobRow> row;
      try {
        row = store_.claim(owner, opt_.lease_s, opt_.max_attempts);
      } catch (const std::exception& e) {
        std::cerr << "tuner serve: claiming a job failed: " << e.what() << "\n";
      }
      if (!row) {
        std::unique_lock<std::mutex> lock(work_mu_);
        work_cv_.wait_for(lock, std::chrono::milliseconds(500));
        continue;
      }
      run_one(*row, owner);
    }
  }

  void run_one(const JobRow& row, const std::string& owner) {
    auto active = std::make_shared<ActiveJob>();
    active->id = row.id;
    active->owner = owner;
    active->cancel = row.cancel_requested;
    active->stop = row.cancel_requested || shutting_down_.load();
    {
      std::lock_guard<std::mutex> lock(active_mu_);
      active_[row.id] = active;
    }
    std::cerr << "tuner serve: job " << row.id << " (" << row.name << ") running, attempt "
              << row.attempts << "\n";
    JobState end = JobState::kFailed;
    std::string error;
    bool release = false;
    try {
      JobOverrides over = server_caps(opt_);
      if (opt_.job_threads > 0) over.threads = opt_.job_threads;
      over.out_dir = data_dir_.string();  // the job's outputs.dir never chooses the folder
      const PreparedJob pj = prepare_job(json::parse(row.job_json), "job " + row.id, over);
      const fs::path folder = job_folder(row.id);
      fs::create_directories(folder);
      if (!fs::exists(folder / "checkpoint.json")) write_job_files(pj, folder);
      CampaignControl control;
      control.stop = &active->stop;
      control.command = "tuner serve (job " + row.id + ")";
      const std::int64_t budget = pj.job.budget.evaluations;
      control.on_progress = [&](const tuner::Progress& p, int run, int runs) {
        const std::int64_t total = budget * runs;
        const std::int64_t done = budget * (run - 1) + p.evaluations;
        json j = {{"run", run},
                  {"runs", runs},
                  {"optimizer", p.optimizer},
                  {"seed", p.seed},
                  {"iteration", p.iteration},
                  {"evaluations", p.evaluations},
                  {"budget", p.budget},
                  {"best_cost", std::isfinite(p.best_cost) ? json(p.best_cost) : json(nullptr)},
                  {"evaluations_per_s", p.evaluations_per_s},
                  {"job_evaluations", done},
                  {"job_budget", total},
                  {"eta_s", p.evaluations_per_s > 0
                                ? json(static_cast<double>(total - done) / p.evaluations_per_s)
                                : json(nullptr)}};
        std::lock_guard<std::mutex> lock(active->mu);
        active->progress = std::move(j);
      };
      const CampaignOutcome outcome = run_campaign(pj, folder, control);
      if (!outcome.interrupted) {
        end = JobState::kSucceeded;
      } else if (active->cancel) {
        end = JobState::kCancelled;
        error = "cancelled by request";
      } else {
        release = true;  // shutting down or lease lost: the checkpoint stays for the next worker
      }
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::string progress;
    {
      std::lock_guard<std::mutex> lock(active->mu);
      if (!active->progress.is_null()) progress = active->progress.dump();
    }
    {
      std::lock_guard<std::mutex> lock(active_mu_);
      active_.erase(row.id);
    }
    try {
      if (active->lease_lost) {
        std::cerr << "tuner serve: job " << row.id << ": lease lost, left to its new worker\n";
      } else if (release) {
        store_.release(row.id, owner);
        std::cerr << "tuner serve: job " << row.id << " paused at its checkpoint\n";
      } else if (store_.finish(row.id, owner, end, error, progress)) {
        std::cerr << "tuner serve: job " << row.id << " " << to_string(end)
                  << (error.empty() ? "" : ": " + error) << "\n";
      }
    } catch (const std::exception& e) {
      std::cerr << "tuner serve: job " << row.id << ": recording the end failed: " << e.what()
                << "\n";
    }
  }

  void heartbeat_loop() {
    while (!shutting_down_) {
      std::vector<std::shared_ptr<ActiveJob>> jobs;
      {
        std::lock_guard<std::mutex> lock(active_mu_);
        for (auto& [id, a] : active_) jobs.push_back(a);
      }
      for (auto& a : jobs) {
        std::string progress;
        {
          std::lock_guard<std::mutex> lock(a->mu);
          if (!a->progress.is_null()) progress = a->progress.dump();
        }
        try {
          const JobStore::Heartbeat hb = store_.heartbeat(a->id, a->owner, opt_.lease_s, progress);
          if (!hb.owned) {
            a->lease_lost = true;
            a->stop = true;
          } else if (hb.cancel_requested) {
            a->cancel = true;
            a->stop = true;
          }
        } catch (const std::exception& e) {
          std::cerr << "tuner serve: heartbeat of job " << a->id << " failed: " << e.what() << "\n";
        }
      }
      std::unique_lock<std::mutex> lock(work_mu_);
      heartbeat_cv_.wait_for(lock, std::chrono::duration<double>(opt_.heartbeat_s),
                             [this] { return shutting_down_.load(); });
    }
  }

  ServeOptions opt_;
  JobStore store_;
  fs::path data_dir_;
  std::string owner_prefix_;
  std::atomic<bool> shutting_down_{false};
  std::mutex active_mu_;
  std::map<std::string, std::shared_ptr<ActiveJob>> active_;
  std::mutex work_mu_;
  std::condition_variable work_cv_, heartbeat_cv_;
  std::vector<std::thread> workers_;
  std::thread heartbeat_;
};

json job_json(Service& svc, const JobRow& r, bool detail) {
  json j = {{"id", r.id},
            {"name", r.name},
            {"state", to_string(r.state)},
            {"location", "/jobs/" + r.id},
            {"submitted_utc", r.submitted_utc},
            {"started_utc", r.started_utc},
            {"finished_utc", r.finished_utc},
            {"updated_utc", r.updated_utc},
            {"attempts", r.attempts},
            {"cancel_requested", r.cancel_requested},
            {"error", r.error}};
  if (!r.idempotency_key.empty()) j["idempotency_key"] = r.idempotency_key;
  if (detail) {
    json progress = r.state == JobState::kRunning ? svc.live_progress(r.id) : json(nullptr);
    if (progress.is_null() && !r.progress_json.empty()) {
      progress = json::parse(r.progress_json, nullptr, false);
      if (progress.is_discarded()) progress = nullptr;
    }
    j["progress"] = progress;
    if (r.state == JobState::kSucceeded)
      j["links"] = {{"result", "/jobs/" + r.id + "/result"},
                    {"gains", "/jobs/" + r.id + "/gains?format=json"},
                    {"report", "/jobs/" + r.id + "/report"}};
  }
  return j;
}

// The finished job of a request path, or an error response (404 unknown, 409 not finished).
std::optional<JobRow> finished_job(Service& svc, const httplib::Request& req,
                                   httplib::Response& res) {
  const std::string id = req.matches[1];
  if (!std::regex_match(id, kIdPattern)) {
    send_error(res, 404, "no job " + id + " (ids are 32 hex digits)");
    return std::nullopt;
  }
  std::optional<JobRow> row = svc.store().get(id);
  if (!row) {
    send_error(res, 404, "no job " + id);
    return std::nullopt;
  }
  if (row->state != JobState::kSucceeded) {
    send_error(res, 409,
               std::string("job ") + id + " is " + to_string(row->state) +
                   "; results exist once it is SUCCEEDED",
               {{"state", to_string(row->state)}});
    return std::nullopt;
  }
  return row;
}

// Wraps a handler: store or file errors become a 500 JSON answer, never a dropped connection.
template <typename F>
httplib::Server::Handler guarded(F f) {
  return [f](const httplib::Request& req, httplib::Response& res) {
    try {
      f(req, res);
    } catch (const std::exception& e) {
      send_error(res, 500, std::string("internal error: ") + e.what());
    }
  };
}

void add_routes(httplib::Server& svr, Service& svc) {
  svr.Get("/health", guarded([&](const httplib::Request&, httplib::Response& res) {
            json counts = json::object();
            for (const auto& [s, n] : svc.store().counts()) counts[to_string(s)] = n;
            send_json(res, 200,
                      {{"status", "ok"},
                       {"version", TUNER_VERSION},
                       {"workers", svc.workers()},
                       {"jobs", counts}});
          }));

  svr.Post(
      "/jobs", guarded([&](const httplib::Request& req, httplib::Response& res) {
        const std::string key = req.get_header_value("Idempotency-Key");
        if (key.size() > 200 ||
            std::any_of(key.begin(), key.end(), [](char c) { return c < 0x21 || c > 0x7e; }))
          return send_error(res, 400,
                            "Idempotency-Key: at most 200 printable ASCII characters "
                            "without spaces");
        json given;
        PreparedJob pj;
        try {
          given = jobs::parse_json_text(req.body, "request body");
          refuse_urdf_outside_working_directory(given);
          pj = prepare_job(given, "request body", server_caps(svc.options()));
        } catch (const jobs::JobError& e) {
          return send_error(res, 400, "invalid job", {{"issues", issues_json(e.issues())}});
        } catch (const std::exception& e) {
          return send_error(res, 400, "invalid job", {{"issues", issues_json({{"", e.what()}})}});
        }
        const std::string canonical = given.dump();
        JobStore::Submitted s;
        try {
          s = svc.store().submit(random_hex(16), pj.job.name, canonical, key,
                                 common::fnv1a64_hex(canonical));
        } catch (const IdempotencyConflict& e) {
          return send_error(res, 409, e.what());
        }
        if (s.created) svc.wake_workers();
        json body = job_json(svc, s.row, false);
        body["created"] = s.created;
        res.set_header("Location", "/jobs/" + s.row.id);
        send_json(res, s.created ? 202 : 200, body);
      }));

  svr.Get("/jobs", guarded([&](const httplib::Request& req, httplib::Response& res) {
            std::optional<JobState> state;
            if (req.has_param("state")) {
              state = job_state_from_string(req.get_param_value("state"));
              if (!state)
                return send_error(res, 400,
                                  "state: \"" + req.get_param_value("state") +
                                      "\" is not a state; allowed: QUEUED, RUNNING, SUCCEEDED, "
                                      "FAILED, CANCELLED");
            }
            int limit = 100000;
            if (req.has_param("limit")) {
              try {
                limit = std::stoi(req.get_param_value("limit"));
              } catch (const std::exception&) {
                limit = -1;
              }
              if (limit < 1) return send_error(res, 400, "limit: must be an integer >= 1");
            }
            json list = json::array();
            for (const JobRow& r : svc.store().list(state, limit))
              list.push_back(job_json(svc, r, false));
            send_json(res, 200, {{"count", list.size()}, {"jobs", list}});
          }));

  svr.Get(R"(/jobs/([^/]+))", guarded([&](const httplib::Request& req, httplib::Response& res) {
            const std::string id = req.matches[1];
            std::optional<JobRow> row =
                std::regex_match(id, kIdPattern) ? svc.store().get(id) : std::nullopt;
            if (!row) return send_error(res, 404, "no job " + id);
            send_json(res, 200, job_json(svc, *row, true));
          }));

  svr.Get(R"(/jobs/([^/]+)/result)",
          guarded([&](const httplib::Request& req, httplib::Response& res) {
            std::optional<JobRow> row = finished_job(svc, req, res);
            if (!row) return;
            res.set_content(results::read_file(svc.job_folder(row->id) / "result.json"),
                            "application/json");
          }));

  svr.Get(
      R"(/jobs/([^/]+)/gains)", guarded([&](const httplib::Request& req, httplib::Response& res) {
        std::optional<JobRow> row = finished_job(svc, req, res);
        if (!row) return;
        const std::string name =
            req.has_param("format") ? req.get_param_value("format") : std::string("json");
        results::GainFormat fmt;
        try {
          fmt = results::gain_format_from_string(name);
        } catch (const std::invalid_argument& e) {
          return send_error(res, 400, std::string("format: ") + e.what());
        }
        const fs::path folder = svc.job_folder(row->id);
        const json record = json::parse(results::read_file(folder / "result.json"));
        const results::GainSet gains =
            results::gain_set_from_record(record, "", std::nullopt, folder.string());
        static const std::map<results::GainFormat, const char*> types = {
            {results::GainFormat::kJson, "application/json"},
            {results::GainFormat::kRos2, "application/yaml"},
            {results::GainFormat::kHeader, "text/x-c"},
            {results::GainFormat::kCsv, "text/csv"}};
        res.set_content(results::render_gains(gains, fmt, ros_node_name(row->name)), types.at(fmt));
      }));

  svr.Get(
      R"(/jobs/([^/]+)/report)", guarded([&](const httplib::Request& req, httplib::Response& res) {
        std::optional<JobRow> row = finished_job(svc, req, res);
        if (!row) return;
        const fs::path report = svc.job_folder(row->id) / "report.html";
        if (!fs::exists(report))
          return send_error(res, 404, "job " + row->id + " has no report (outputs.report false)");
        res.set_content(results::read_file(report), "text/html; charset=utf-8");
      }));

  svr.Delete(R"(/jobs/([^/]+))", guarded([&](const httplib::Request& req, httplib::Response& res) {
               const std::string id = req.matches[1];
               if (!std::regex_match(id, kIdPattern)) return send_error(res, 404, "no job " + id);
               JobRow after;
               switch (svc.store().cancel(id, &after)) {
                 case JobStore::CancelOutcome::kNotFound:
                   return send_error(res, 404, "no job " + id);
                 case JobStore::CancelOutcome::kCancelled:
                   return send_json(res, 200, job_json(svc, after, false));
                 case JobStore::CancelOutcome::kRequested:
                   svc.request_stop(id);
                   return send_json(res, 202, job_json(svc, after, false));
                 case JobStore::CancelOutcome::kAlreadyFinished:
                   return send_error(
                       res, 409,
                       std::string("job ") + id + " already ended " + to_string(after.state),
                       {{"state", to_string(after.state)}});
               }
             }));
}

// Holds an exclusive lock on "<db>.lock" for the life of the process (released by the kernel
// when the process dies, also on kill -9): one server per database, so at start-up every
// RUNNING job belongs to a dead worker.
int lock_database(const std::string& db_path) {
  const std::string path = db_path + ".lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + path);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

}  // namespace

int run_serve(const ServeOptions& o) {
  if (o.token.empty() && !is_loopback_host(o.host)) {
    std::cerr << "tuner serve: --host " << o.host
              << ": refusing to listen on a non-loopback address without --token (or "
                 "TUNER_TOKEN)\n";
    return 2;
  }
  if (o.db_path.empty()) {
    std::cerr << "tuner serve: --db: required\n";
    return 2;
  }
  fs::path data_dir = o.data_dir;
  if (data_dir.empty()) {
    const fs::path db(o.db_path);
    data_dir = db.parent_path() / (db.stem().string() + "-runs");
  }
  const int lock_fd = lock_database(o.db_path);
  if (lock_fd < 0) {
    std::cerr << "tuner serve: --db " << o.db_path << ": another tuner serve uses this database ("
              << o.db_path << ".lock is held)\n";
    return 2;
  }
  fs::create_directories(data_dir / "jobs");

  // SIGINT / SIGTERM are taken by sigwait() below; every thread inherits the blocked mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  Service svc(o, data_dir);
  const int recovered = svc.store().expire_all_leases();
  if (recovered > 0)
    std::cerr << "tuner serve: " << recovered
              << " job(s) were RUNNING when the last server stopped; they resume from their "
                 "checkpoints\n";

  HttpLimits limits;
  limits.max_connections = o.max_connections;
  limits.header_timeout_s = o.header_timeout_s;
  limits.request_timeout_s = o.request_timeout_s;
  limits.max_request_bytes = o.max_body_bytes + (64u << 10);  // the body and its headers
  GuardedServer svr(limits);
  svr.set_payload_max_length(o.max_body_bytes);
  svr.set_keep_alive_timeout(5);
  svr.set_keep_alive_max_count(1000);
  // Without it, Nagle's algorithm holds each small response of a kept-alive connection until
  // the client's delayed ACK (about 40 ms per request).
  svr.set_tcp_nodelay(true);
  const std::string bearer = o.token.empty() ? "" : "Bearer " + o.token;
  // After the headers, before the body is read: the token, then the framing of the body.
  // After the headers, before the body is read: the token, then the framing of the body. A
  // refused request's body is never read, so its connection closes after the answer; a client
  // that asks "Expect: 100-continue" gets the answer instead of the go-ahead.
  const std::size_t max_body = o.max_body_bytes;
  auto refusal = [bearer, max_body](const httplib::Request& req, httplib::Response& res) {
    if (!bearer.empty() && !same_secret(req.get_header_value("Authorization"), bearer)) {
      res.set_header("WWW-Authenticate", "Bearer");
      send_error(res, 401, "missing or wrong bearer token (header Authorization: Bearer TOKEN)");
      return 401;
    }
    if (req.has_header("Transfer-Encoding")) {
      // A chunked body has no length to check before reading it: the client sends one.
      send_error(res, 411, "send the body with a Content-Length (chunked bodies are not read)");
      return 411;
    }
    const std::string length = req.get_header_value("Content-Length");
    const bool digits = !length.empty() && std::all_of(length.begin(), length.end(),
                                                       [](char c) { return c >= '0' && c <= '9'; });
    if (digits && (length.size() > 18 || std::stoull(length) > max_body)) {
      send_error(res, 413, "request body larger than " + std::to_string(max_body) + " bytes");
      return 413;
    }
    return 0;
  };
  svr.set_pre_routing_handler([refusal](const httplib::Request& req, httplib::Response& res) {
    if (refusal(req, res) == 0) return httplib::Server::HandlerResponse::Unhandled;
    close_connection_after_response();
    return httplib::Server::HandlerResponse::Handled;
  });
  svr.set_expect_100_continue_handler(
      [refusal](const httplib::Request& req, httplib::Response& res) {
        const int status = refusal(req, res);
        if (status == 0) return 100;
        close_connection_after_response();
        return status;
      });
  svr.set_error_handler([&o](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 413) close_connection_after_response();
    if (res.status == 413)
      send_error(res, 413,
                 "request body larger than " + std::to_string(o.max_body_bytes) + " bytes");
    else if (res.status == 404)
      send_error(res, 404, "no such endpoint (see docs/service.md)");
    else
      send_error(res, res.status, "HTTP error " + std::to_string(res.status));
  });
  add_routes(svr, svc);

  // cpp-httplib listens with a backlog of 5 (compiled into Debian's library): a burst of
  // clients would be reset. Keep the socket to listen again with a deeper queue after binding.
  int listen_fd = -1;
  svr.set_socket_options([&listen_fd](int fd) {
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    listen_fd = fd;
  });
  int port = o.port;
  if (port == 0) {
    port = svr.bind_to_any_port(o.host);
    if (port <= 0) {
      std::cerr << "tuner serve: cannot bind " << o.host << "\n";
      return 1;
    }
  } else if (!svr.bind_to_port(o.host, port)) {
    std::cerr << "tuner serve: cannot bind " << o.host << ":" << port << "\n";
    return 1;
  }
  if (listen_fd >= 0) ::listen(listen_fd, 1024);
  svc.start_workers();
  std::thread http([&] { svr.listen_after_bind(); });
  std::cerr << "tuner serve: listening on http://" << o.host << ":" << port << " (" << o.workers
            << " worker(s), database " << o.db_path << ", run folders " << data_dir.string() << ")"
            << std::endl;

  int sig = 0;
  sigwait(&signals, &sig);
  std::cerr << "tuner serve: stopping (signal " << sig
            << "); running jobs keep their checkpoints\n";
  svr.stop();
  http.join();
  svc.shutdown();
  ::close(lock_fd);
  return 0;
}

}  // namespace tuner_cli
