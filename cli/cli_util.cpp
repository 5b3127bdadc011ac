#include "cli/cli_util.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>

namespace veneer::cli {

Args::Args(int argc, char** argv, std::vector<std::string> flags) {
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      std::string name = a.substr(2), value;
      size_t eq = name.find('=');
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      } else if (std::find(flags.begin(), flags.end(), name) == flags.end() && i + 1 < argc) {
        value = argv[++i];
      }
      options_.emplace_back(name, value);
    } else if (a.size() == 2 && a[0] == '-' && a[1] != '-' && i + 1 < argc &&
               std::find(flags.begin(), flags.end(), a.substr(1)) == flags.end()) {
      options_.emplace_back(a.substr(1), argv[++i]);  // short form: -j 2
    } else {
      positional_.push_back(a);
    }
  }
}

bool Args::has(const std::string& name) const {
  for (const auto& [n, v] : options_)
    if (n == name) return true;
  return false;
}

std::optional<std::string> Args::get(const std::string& name) const {
  std::optional<std::string> out;
  for (const auto& [n, v] : options_)
    if (n == name) out = v;  // the last one wins
  return out;
}

std::string Args::get_or(const std::string& name, const std::string& fallback) const {
  auto v = get(name);
  return v ? *v : fallback;
}

std::optional<double> Args::number(const std::string& name, double fallback) const {
  auto v = get(name);
  if (!v) return fallback;
  char* end = nullptr;
  double d = std::strtod(v->c_str(), &end);
  if (v->empty() || !end || *end != '\0' || !std::isfinite(d)) {
    std::fprintf(stderr, "error: --%s expects a number, got '%s'\n", name.c_str(), v->c_str());
    return std::nullopt;
  }
  return d;
}

std::optional<double> Args::whole(const std::string& name, double fallback, double lo, double hi) const {
  auto d = number(name, fallback);
  if (!d) return std::nullopt;
  if (std::floor(*d) != *d || *d < lo || *d > hi) {
    std::fprintf(stderr, "error: --%s expects a whole number in %.15g..%.15g, got '%s'\n", name.c_str(), lo, hi,
                 get(name).value_or("").c_str());
    return std::nullopt;
  }
  return d;
}

std::vector<std::string> Args::unknown(const std::vector<std::string>& known) const {
  std::vector<std::string> out;
  for (const auto& [n, v] : options_)
    if (std::find(known.begin(), known.end(), n) == known.end()) out.push_back(n);
  return out;
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return std::filesystem::equivalent(a, b, ec) && !ec;
}

ProgressBar::ProgressBar(std::string label)
    : label_(std::move(label)), tty_(isatty(2) != 0), start_(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() { done(); }

void ProgressBar::update(double fraction) {
  if (!tty_ || finished_) return;
  fraction = std::clamp(fraction, 0.0, 1.0);
  int permille = int(fraction * 1000);
  if (permille == last_permille_) return;
  last_permille_ = permille;
  const int width = 30;
  int filled = int(fraction * width);
  std::string bar(size_t(filled), '#');
  bar.resize(width, '.');
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "\r%s [%s] %5.1f%% %6.1fs", label_.c_str(), bar.c_str(), fraction * 100, secs);
  std::fflush(stderr);
}

void ProgressBar::done() {
  if (!tty_ || finished_) return;
  finished_ = true;
  if (last_permille_ >= 0) std::fprintf(stderr, "\r\033[K");
}

}  // namespace veneer::cli
