// The measuring stick: how different two textured assets look (Lindstrom and Turk's image RMS).
//
// Both assets are rendered by core/render/raster.h from the same cameras, which are framed on
// the REFERENCE's bounds only (so a candidate that moved or shrank shows it), at width x height,
// in each requested mode. Per view and mode:
//
//   d_RMS = sqrt( 1/(m n) * sum over all m n pixels of (y0 - y1)^2 )
//
// with y the Rec. 601 luma of the 8-bit sRGB pixel, y = 0.299 R + 0.587 G + 0.114 B (0..255),
// computed on the stored 8-bit values as Lindstrom and Turk do, background pixels included (the
// background is the constant grey kRenderBackground). Also the fraction of pixels whose coverage
// differs (one model drawn there, the other not). Identical inputs give exactly 0 for both, and
// so does any reordering of triangles, wedges, positions or triangle corners.
//
// Means per mode: mean_rms is the arithmetic mean of the per-view d_RMS (the figure to quote);
// pooled_rms is sqrt of the mean of the per-view squares (the RMS over all views' pixels).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/asset.h"
#include "core/render/raster.h"
#include "core/status.h"

namespace veneer::core {

struct EvalOptions {
  int width = 800;   // pixels, 1..kMaxRenderSize
  int height = 600;  // pixels, 1..kMaxRenderSize
  int views = 10;    // cameras from make_views(), 1..1000
  std::vector<RenderMode> modes = {RenderMode::kUnlit, RenderMode::kLit};  // at least one
  // When not empty: the directory (created when missing) gets, per view v and mode m,
  // view{v}-{m}-ref.png, view{v}-{m}-cand.png and view{v}-{m}-diff.png. The difference image is
  // a heat map of |y0 - y1| amplified 4x (black 0, red, yellow, white from 64 luma levels up).
  std::string png_dir;
  // Called after each view with the fraction done (0..1]; may be empty.
  std::function<void(double)> progress;
};

struct ViewScore {
  int view = 0;  // index into make_views()
  RenderMode mode = RenderMode::kUnlit;
  Camera camera;
  double rms = 0;                  // d_RMS, luma levels 0..255
  double coverage_difference = 0;  // fraction of the m n pixels covered by exactly one model
  double reference_ms = 0;         // wall time of the reference render
  double candidate_ms = 0;         // wall time of the candidate render
};

struct ModeSummary {
  RenderMode mode = RenderMode::kUnlit;
  double mean_rms = 0;
  double pooled_rms = 0;
  double max_rms = 0;
  double mean_coverage_difference = 0;
  double mean_reference_ms = 0;
  double mean_candidate_ms = 0;
};

struct EvalReport {
  int width = 0, height = 0;
  size_t reference_triangles = 0, candidate_triangles = 0;
  std::vector<ViewScore> views;      // view-major, then modes in EvalOptions order
  std::vector<ModeSummary> summary;  // one per mode, in EvalOptions order
  double prepare_ms = 0;             // decoding textures and expanding both meshes
  std::vector<std::string> warnings; // from prepare_asset(), prefixed "reference: "/"candidate: "
};

// Errors: kInvalidInput for options out of range or a reference without triangles; the
// prepare_asset() errors of either asset, prefixed "reference"/"candidate"; kIoError when
// png_dir cannot be created or written.
Result<EvalReport> evaluate(const Asset& reference, const Asset& candidate, const EvalOptions& options);

// Rec. 601 luma of an 8-bit sRGB pixel, 0..255.
inline double luma601(uint8_t r, uint8_t g, uint8_t b) { return 0.299 * r + 0.587 * g + 0.114 * b; }

// {"width","height","reference_triangles","candidate_triangles","prepare_ms","warnings",
//  "views":[{"view","mode","azimuth_deg","elevation_deg","rms","coverage_difference",
//            "reference_ms","candidate_ms"}],
//  "summary":[{"mode","mean_rms","pooled_rms","max_rms","mean_coverage_difference",
//              "mean_reference_ms","mean_candidate_ms"}]}
nlohmann::json to_json(const EvalReport& report);

}  // namespace veneer::core
