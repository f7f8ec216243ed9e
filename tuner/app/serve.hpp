// `tuner serve`: the HTTP job service (docs/service.md). Jobs are validated on submission,
// stored in SQLite (serve_store.hpp) and run by worker threads through run_campaign(), each in
// <data>/jobs/<id>/, with a checkpoint after every optimizer batch; a restarted server resumes
// RUNNING jobs from their checkpoints.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace tuner_cli {

struct ServeOptions {
  std::string db_path;   ///< SQLite file (created when missing)
  std::string data_dir;  ///< run folders; default: "<db without extension>-runs"
  std::string host = "127.0.0.1";
  int port = 8080;      ///< 0 = any free port (printed on stderr)
  int workers = 1;      ///< job threads; 0 = accept jobs but run none
  int job_threads = 0;  ///< evaluator threads per job; 0 = the job's `threads`
  std::string token;    ///< bearer token; required for a non-loopback host
  std::size_t max_body_bytes = 1 << 20;
  double request_timeout_s = 10.0;         ///< body + handler of a request, and each write
  double header_timeout_s = 10.0;          ///< request line + headers of a request
  int max_connections = 256;               ///< connections served at once; more are answered 503
  int max_attempts = 10;                   ///< starts of one job before it is FAILED
  std::int64_t max_job_memory_mib = 4096;  ///< largest /limits/memory_mib a job may ask for
  double max_job_plant_steps = 1e11;       ///< largest /limits/plant_steps a job may ask for
  double lease_s = 30.0;                   ///< worker lease; renewed every heartbeat_s
  double heartbeat_s = 1.0;
};

/// True for a numeric address in 127.0.0.0/8, ::1, and the name "localhost" (other names are
/// not resolved: they count as non-loopback).
bool is_loopback_host(const std::string& host);

/// Runs the service until SIGINT or SIGTERM. Returns 0 after a clean stop (running jobs keep
/// their checkpoints and resume at the next start), 2 for bad options (non-loopback host
/// without a token, the database used by another server), 1 for other start-up failures.
int run_serve(const ServeOptions& options);

}  // namespace tuner_cli
