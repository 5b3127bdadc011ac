#include "core/render/eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

namespace veneer::core {

namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// black -> red -> yellow -> white over t in [0, 1]
void heat(double t, uint8_t* out) {
  t = std::clamp(t, 0.0, 1.0) * 3.0;
  double r = std::min(1.0, t), g = std::clamp(t - 1.0, 0.0, 1.0), b = std::clamp(t - 2.0, 0.0, 1.0);
  out[0] = uint8_t(std::lround(255 * r));
  out[1] = uint8_t(std::lround(255 * g));
  out[2] = uint8_t(std::lround(255 * b));
  out[3] = 255;
}

struct Comparison {
  double rms = 0;
  double coverage_difference = 0;
};

Comparison compare(const RenderImage& a, const RenderImage& b, RenderImage* diff) {
  const size_t n = size_t(a.width) * a.height;
  if (diff != nullptr) {
    diff->width = a.width;
    diff->height = a.height;
    diff->rgba.assign(4 * n, 0);
    diff->coverage.assign(n, 1);
  }
  double sum = 0;
  size_t coverage = 0;
  // one pass in pixel order: the sum is the same bits every run
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* p = &a.rgba[4 * i];
    const uint8_t* q = &b.rgba[4 * i];
    double d = luma601(p[0], p[1], p[2]) - luma601(q[0], q[1], q[2]);
    sum += d * d;
    if (a.coverage[i] != b.coverage[i]) ++coverage;
    if (diff != nullptr) heat(4.0 * std::fabs(d) / 255.0, &diff->rgba[4 * i]);
  }
  Comparison c;
  c.rms = std::sqrt(sum / double(n));
  c.coverage_difference = double(coverage) / double(n);
  return c;
}

}  // namespace

Result<EvalReport> evaluate(const Asset& reference, const Asset& candidate, const EvalOptions& options) {
  if (options.width < 1 || options.height < 1 || options.width > kMaxRenderSize ||
      options.height > kMaxRenderSize)
    return invalid_input("image size " + std::to_string(options.width) + "x" +
                         std::to_string(options.height) + " is outside 1.." + std::to_string(kMaxRenderSize));
  if (options.views < 1 || options.views > 1000)
    return invalid_input("view count " + std::to_string(options.views) + " is outside 1..1000");
  if (options.modes.empty()) return invalid_input("no render mode requested");
  if (reference.mesh.triangle_count() == 0) return invalid_input("the reference has no triangles");

  EvalReport report;
  report.width = options.width;
  report.height = options.height;
  report.reference_triangles = reference.mesh.triangle_count();
  report.candidate_triangles = candidate.mesh.triangle_count();

  auto start = std::chrono::steady_clock::now();
  Result<PreparedAsset> ref = prepare_asset(reference);
  if (!ref) return ref.status().with_context("reference");
  Result<PreparedAsset> cand = prepare_asset(candidate);
  if (!cand) return cand.status().with_context("candidate");
  report.prepare_ms = ms_since(start);
  for (const std::string& w : ref->warnings) report.warnings.push_back("reference: " + w);
  for (const std::string& w : cand->warnings) report.warnings.push_back("candidate: " + w);

  namespace fs = std::filesystem;
  if (!options.png_dir.empty()) {
    std::error_code ec;
    fs::create_directories(options.png_dir, ec);
    if (ec) return io_error("cannot create " + options.png_dir + ": " + ec.message());
  }

  const std::vector<Camera> cameras = make_views(ref->bounds, options.views, options.width, options.height);
  for (const Camera& cam : cameras) {
    // the renderer works in 32-bit floats: past about 1e37 units the cameras stand at infinity
    // and nothing would be drawn (a score of 0 that says nothing)
    const bool finite = std::isfinite(cam.eye[0]) && std::isfinite(cam.eye[1]) && std::isfinite(cam.eye[2]) &&
                        std::isfinite(float(cam.far_plane));
    if (!finite) {
      char msg[200];
      std::snprintf(msg, sizeof msg,
                    "the reference spans %.3g units, too far for the renderer's 32-bit cameras (about 1e37 "
                    "units at most); scale both models down by the same factor",
                    ref->bounds.diagonal());
      return invalid_input(msg);
    }
  }
  for (size_t v = 0; v < cameras.size(); ++v) {
    for (RenderMode mode : options.modes) {
      ViewScore score;
      score.view = int(v);
      score.mode = mode;
      score.camera = cameras[v];
      auto t0 = std::chrono::steady_clock::now();
      RenderImage a = render(*ref, cameras[v], options.width, options.height, mode);
      score.reference_ms = ms_since(t0);
      auto t1 = std::chrono::steady_clock::now();
      RenderImage b = render(*cand, cameras[v], options.width, options.height, mode);
      score.candidate_ms = ms_since(t1);
      RenderImage diff;
      Comparison c = compare(a, b, options.png_dir.empty() ? nullptr : &diff);
      score.rms = c.rms;
      score.coverage_difference = c.coverage_difference;
      if (!options.png_dir.empty()) {
        std::string stem = (fs::path(options.png_dir) /
                            ("view" + std::to_string(v) + "-" + render_mode_name(mode))).string();
        VENEER_RETURN_IF_ERROR(write_png(stem + "-ref.png", a));
        VENEER_RETURN_IF_ERROR(write_png(stem + "-cand.png", b));
        VENEER_RETURN_IF_ERROR(write_png(stem + "-diff.png", diff));
      }
      report.views.push_back(score);
    }
    if (options.progress) options.progress(double(v + 1) / double(cameras.size()));
  }

  for (RenderMode mode : options.modes) {
    ModeSummary s;
    s.mode = mode;
    double squares = 0;
    int n = 0;
    for (const ViewScore& v : report.views) {
      if (v.mode != mode) continue;
      ++n;
      s.mean_rms += v.rms;
      squares += v.rms * v.rms;
      s.max_rms = std::max(s.max_rms, v.rms);
      s.mean_coverage_difference += v.coverage_difference;
      s.mean_reference_ms += v.reference_ms;
      s.mean_candidate_ms += v.candidate_ms;
    }
    if (n > 0) {
      s.mean_rms /= n;
      s.pooled_rms = std::sqrt(squares / n);
      s.mean_coverage_difference /= n;
      s.mean_reference_ms /= n;
      s.mean_candidate_ms /= n;
    }
    report.summary.push_back(s);
  }
  return report;
}

nlohmann::json to_json(const EvalReport& report) {
  nlohmann::json j;
  j["width"] = report.width;
  j["height"] = report.height;
  j["reference_triangles"] = report.reference_triangles;
  j["candidate_triangles"] = report.candidate_triangles;
  j["prepare_ms"] = report.prepare_ms;
  j["warnings"] = report.warnings;
  nlohmann::json views = nlohmann::json::array();
  for (const ViewScore& v : report.views) {
    views.push_back({{"view", v.view},
                     {"mode", render_mode_name(v.mode)},
                     {"azimuth_deg", v.camera.azimuth_deg},
                     {"elevation_deg", v.camera.elevation_deg},
                     {"rms", v.rms},
                     {"coverage_difference", v.coverage_difference},
                     {"reference_ms", v.reference_ms},
                     {"candidate_ms", v.candidate_ms}});
  }
  j["views"] = std::move(views);
  nlohmann::json summary = nlohmann::json::array();
  for (const ModeSummary& s : report.summary) {
    summary.push_back({{"mode", render_mode_name(s.mode)},
                       {"mean_rms", s.mean_rms},
                       {"pooled_rms", s.pooled_rms},
                       {"max_rms", s.max_rms},
                       {"mean_coverage_difference", s.mean_coverage_difference},
                       {"mean_reference_ms", s.mean_reference_ms},
                       {"mean_candidate_ms", s.mean_candidate_ms}});
  }
  j["summary"] = std::move(summary);
  return j;
}

}  // namespace veneer::core
