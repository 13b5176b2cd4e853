// Drawing with gnuplot (Debian's gnuplot-nox), shared by `hannibal report` and `hannibal sweep`.
#pragma once

#include <filesystem>
#include <string>

namespace hannibal::launcher {

// Whether a gnuplot executable is on the PATH.
bool gnuplot_available();
// Throws std::runtime_error when gnuplot is not installed (naming the package to install).
void require_gnuplot();
// A path as a single-quoted gnuplot string.
std::string gnuplot_quote(const std::filesystem::path& p);
// Runs a gnuplot script; throws std::runtime_error naming the script when gnuplot fails.
void run_gnuplot(const std::filesystem::path& script);

}  // namespace hannibal::launcher
