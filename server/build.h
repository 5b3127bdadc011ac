// Build jobs: source bytes in the store -> progressive record -> wire format -> store files.
//
// One build: core::import_memory (allow_external_files = false: an upload can only use what it
// carries) -> core::build_progressive -> proto::encode -> base.vnb, batch-NNNNN.vns,
// textures/<i>.<ext> (pm.base.images[i] under proto::texture_file_name), info.json, and
// manifest.json last. Every batch is decoded again before anything is stored (a build that
// would serve undecodable bytes fails instead). A failed build leaves status.json "failed" with
// the code and reason and removes whatever outputs it had written: never a half model.
//
// Base size (BuildOptions::base_faces == 0, the default): max(256, faces / 100), so the base is
// about 1% of the input or a few hundred triangles, whichever is more (never above the input).
// The decimator may stop above it when no legal collapse is left; the record starts there.
//
// info.json (the server's index of a model; clients read the manifest):
//   {"id", "options", "format", "faces": full faces, "base_faces", "splits",
//    "levels": [{"name", "splits", "faces", "error"}...] finest first,
//    "batches": [{"file", "bytes", "splits_end", "faces_end"}...], "images": [file names]}
//
// BuildQueue is the bounded worker pool: N threads, at most `capacity` queued jobs (submit()
// answers kFull beyond that; HTTP maps it to 503 + Retry-After). Progress lives in memory
// (progress()); status.json records state changes only.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/io/import.h"
#include "core/status.h"
#include "server/store.h"

namespace veneer::server {

struct BuildOptions {
  size_t base_faces = 0;  // 0: max(256, faces / 100)
  bool paper = false;     // the decimator's paper mode
  size_t batch_bytes = 32 * 1024;
  bool endpoint = false;  // DecimateOptions::Placement::kEndpoint (fewer bytes, coarser levels)

  // "v1;base=0;paper=0;batch=32768", with ";placement=endpoint" when asked: part of the model id.
  std::string canonical() const;
};

// Parses the canonical string or query-style values ("base_faces", "paper", "batch_bytes",
// "placement" = optimal | endpoint);
// kInvalidInput on garbage.
Result<BuildOptions> parse_build_options(const std::string& canonical);
Result<BuildOptions> build_options_from_query(const std::multimap<std::string, std::string>& params);

// "glb", "gltf", "obj" (the source file's extension), "" for kUnknown.
const char* format_extension(core::FileFormat f);
core::FileFormat format_from_extension(const std::string& ext);

// Imports upload bytes the way a build will (no external files). The importer's Status on error.
Result<core::Asset> import_upload(const std::vector<uint8_t>& bytes, core::FileFormat format);

// Runs one build of a model whose directory holds source.<ext> and status.json. `progress`
// (may be empty) is called with 0..1 and returns false to cancel: a cancelled build goes back to
// "queued" on disk (it resumes at the next start); any other error writes the failed status.
// An exception (a bug, memory exhausted) is caught: that model fails with kInternal, the caller
// goes on.
Status run_build(Store& store, const std::string& id, const std::function<bool(double)>& progress);

class BuildQueue {
 public:
  enum class Submit { kQueued, kAlreadyQueued, kFull };

  BuildQueue(Store& store, size_t workers, size_t capacity);
  ~BuildQueue();  // stop()
  BuildQueue(const BuildQueue&) = delete;
  BuildQueue& operator=(const BuildQueue&) = delete;

  // Queues a build of `id`. force ignores the capacity (builds resumed at start).
  Submit submit(const std::string& id, bool force = false);
  // Progress of a queued or running build (0 when queued), or -1 when unknown.
  double progress(const std::string& id) const;
  bool active(const std::string& id) const;
  // Stops taking jobs; waits for the running ones to finish (queued ones stay queued on disk
  // and resume at the next start).
  void stop();
  // Blocks until nothing is queued or running, or `seconds` pass; true when idle.
  bool wait_idle(double seconds);

  size_t queued() const;
  size_t running() const;
  uint64_t failed_total() const { return failed_.load(); }
  uint64_t completed_total() const { return completed_.load(); }

  // Called after each build with the id and its result (for the CLI's summary lines).
  void on_finished(std::function<void(const std::string&, const Status&, double seconds)> fn);

 private:
  void work();

  Store& store_;
  size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_, idle_cv_;
  std::deque<std::string> queue_;
  std::map<std::string, double> progress_;  // queued and running ids
  size_t running_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
  std::mutex stop_mu_;  // stop() may be called from the signal thread and main at once
  std::atomic<uint64_t> failed_{0}, completed_{0};
  std::function<void(const std::string&, const Status&, double)> finished_;
};

}  // namespace veneer::server
