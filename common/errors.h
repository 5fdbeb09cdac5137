// Typed exceptions and the exit codes every xparam executable maps them to.
#pragma once

#include <stdexcept>
#include <string>

namespace xparam {

/// Exit codes documented in the README.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,       ///< runtime or algorithm failure
  kExitUsage = 2,         ///< bad command line
  kExitInvalidInput = 3,  ///< an input file is missing, malformed or unsuitable
};

/// An input file (or value derived from one) is unusable. `file` names it; `what()` is the
/// full one-line message "<file>: <problem>".
class InvalidInputError : public std::runtime_error {
 public:
  InvalidInputError(const std::string& file, const std::string& problem)
      : std::runtime_error(file.empty() ? problem : file + ": " + problem),
        file_(file),
        problem_(problem) {}
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  std::string problem_;
};

/// The command line is wrong (unknown flag, missing value, conflicting options).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An algorithm could not produce a valid result on valid input. The message names the
/// function and what failed, e.g. "solve_mean_value_embedding: part 3: factorization failed".
class AlgorithmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace xparam
