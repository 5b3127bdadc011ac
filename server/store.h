// The content-addressed filesystem store: one directory per model, files written atomically.
//
//   STORE/VERSION                          "veneer-store 1" (other versions are refused)
//   STORE/models/<id>/status.json          while building or after a failure:
//                                          {"state": "queued"|"running"|"failed", "progress": 0..1,
//                                           "code": ..., "reason": ..., "options": ..., "format": ...}
//   STORE/models/<id>/source.<glb|gltf|obj> the uploaded bytes, so a build resumes after a restart
//   STORE/models/<id>/name.txt             the display name (display_name() of the file's name),
//                                          when the upload or veneer build gave one
//   STORE/models/<id>/base.vnb, batch-00000.vns, ..., textures/<name>   (proto/proto.h)
//   STORE/models/<id>/info.json            the server's index: name, level table, batch split counts
//   STORE/models/<id>/lod-<key>.glb        materialized levels (a cache; safe to delete)
//   STORE/models/<id>/manifest.json        written LAST: its presence means the model is complete
//
// Model id: FNV-1a-128 (server/hash.h) of the input bytes, a zero byte and the canonical build
// options string, as 32 lower-case hex characters. Every id is checked against ^[0-9a-f]{32}$
// and every file name against [A-Za-z0-9._-]+ (not "." or "..", not a temporary name) before
// any path is made from it, so no request can name a file outside its model directory.
//
// Writes go to ".tmp-<random>" in the destination directory, are fsynced, renamed into place
// and the directory fsynced: a reader sees the old file or the new one, never half of one.
// open() removes leftover temporaries (a crash mid-write), deletes model directories that
// never received their source (a crash mid-upload), and lists the models that have a source
// but no manifest and did not fail: the caller re-queues them.
//
// Thread safety: Store holds no mutable state; concurrent calls are safe as far as the
// filesystem's rename atomicity goes. Errors are kIoError (the OS failed), kNotFound,
// kUnsupportedVersion (STORE/VERSION names another version) and kInvalidInput (bad id/name).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"

namespace veneer::server {

inline constexpr const char* kStoreVersion = "veneer-store 1";

bool valid_id(const std::string& id);
// One path component: [A-Za-z0-9._-]+, not "." or "..", not starting with ".tmp-".
bool valid_file_name(const std::string& name);
// "name" or "textures/name" with valid_file_name components.
bool valid_relative_path(const std::string& rel);

// The id of a model built from `bytes` with `options` (the canonical options string).
std::string make_model_id(const void* bytes, size_t size, const std::string& options);

enum class ModelState { kMissing, kQueued, kRunning, kFailed, kReady };
const char* model_state_name(ModelState s);

struct ModelStatus {
  ModelState state = ModelState::kMissing;
  double progress = 0;
  std::string code;     // status_code_name() of the failure
  std::string reason;   // one line, for the failed state
  std::string options;  // canonical build options string
  std::string format;   // "glb", "gltf" or "obj": the source's extension
};

// What a person calls a model added from `file_name` (a path or an upload's name hint): its base
// name without the extension, keeping well-formed UTF-8 only (stray, overlong and surrogate
// bytes dropped) without control characters, at most 100 bytes (whole characters), spaces
// trimmed; "" when nothing is left. name() and set_name() clean the same way.
std::string display_name(const std::string& file_name);

class Store {
 public:
  // Opens (creating when absent) the store at `root`, cleans it and lists unfinished builds.
  static Result<std::unique_ptr<Store>> open(const std::string& root);

  const std::string& root() const { return root_; }
  // Models with a source, no manifest and no failure, found by open(): to be re-queued.
  const std::vector<std::string>& recovered() const { return recovered_; }
  // Temporary files and incomplete directories open() removed.
  size_t cleaned() const { return cleaned_; }

  // Absolute paths; `id` and `rel` must be valid (asserted).
  std::string model_dir(const std::string& id) const;
  std::string path(const std::string& id, const std::string& rel) const;

  // Creates the model directory (ok when it exists).
  Status create_model(const std::string& id);
  // Writes a file atomically; creates textures/ when needed, never the model directory.
  Status write_file(const std::string& id, const std::string& rel, const void* data, size_t size);
  Status write_json(const std::string& id, const std::string& rel, const nlohmann::json& j);
  Result<std::vector<uint8_t>> read_file(const std::string& id, const std::string& rel) const;
  Result<nlohmann::json> read_json(const std::string& id, const std::string& rel) const;
  bool exists(const std::string& id, const std::string& rel) const;
  Status remove_file(const std::string& id, const std::string& rel);

  // kReady when manifest.json exists, else what status.json says, else kMissing (a directory
  // with a source but no status counts as queued).
  ModelStatus status(const std::string& id) const;
  Status set_status(const std::string& id, const ModelStatus& status);
  // "source.glb" etc., or "" when the model has no source.
  std::string source_name(const std::string& id) const;
  // The model's display name (name.txt, written when it was first added), or "" when it has none.
  std::string name(const std::string& id) const;
  Status set_name(const std::string& id, const std::string& name);
  // Removes every file but the source, name.txt, status.json and files being written (temporary
  // names: another request's; open() cleans leftovers) (before a rebuild, after a failure).
  Status discard_outputs(const std::string& id);
  // Deletes the model directory (renamed away first, so it disappears at once).
  Status remove(const std::string& id);

  // Ids of complete models (manifest present), sorted.
  std::vector<std::string> list_ready() const;
  // Bytes of every file in the store.
  uint64_t size_bytes() const;

 private:
  explicit Store(std::string root) : root_(std::move(root)) {}
  Status recover();

  std::string root_;
  std::vector<std::string> recovered_;
  size_t cleaned_ = 0;
};

// Writes `size` bytes to `path` through a temporary file in the same directory (fsync + rename
// + directory fsync). For callers outside a store too.
Status write_file_atomic(const std::string& path, const void* data, size_t size);
Result<std::vector<uint8_t>> read_whole_file(const std::string& path);

}  // namespace veneer::server
