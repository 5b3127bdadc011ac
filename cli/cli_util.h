// Small helpers shared by the subcommands: argument parsing and a terminal progress bar.
#pragma once

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace veneer::cli {

// Parses "--name value", "--name=value" and "--flag" options; everything else is positional.
// `flags` lists the options that take no value.
class Args {
 public:
  Args(int argc, char** argv, std::vector<std::string> flags);
  const std::vector<std::string>& positional() const { return positional_; }
  bool has(const std::string& name) const;
  std::optional<std::string> get(const std::string& name) const;
  std::string get_or(const std::string& name, const std::string& fallback) const;
  // Parses a finite number; on garbage, NaN or infinity prints an error and returns nullopt (the
  // caller exits 2).
  std::optional<double> number(const std::string& name, double fallback) const;
  // Parses a whole number in [lo, hi]; otherwise prints an error naming the range and returns
  // nullopt (the caller exits 2).
  std::optional<double> whole(const std::string& name, double fallback, double lo, double hi) const;
  // Options given that are not in `known` (for "unknown option" errors).
  std::vector<std::string> unknown(const std::vector<std::string>& known) const;

 private:
  std::vector<std::string> positional_;
  std::vector<std::pair<std::string, std::string>> options_;
};

// True when both paths name one existing file (so writing `b` would overwrite the input `a`).
bool same_file(const std::string& a, const std::string& b);

// A one-line progress bar on stderr, drawn only when stderr is a terminal.
class ProgressBar {
 public:
  explicit ProgressBar(std::string label);
  ~ProgressBar();
  void update(double fraction);  // 0..1, cheap to call often
  void done();

 private:
  std::string label_;
  bool tty_;
  int last_permille_ = -1;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace veneer::cli
