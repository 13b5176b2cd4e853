// Plots of a run with gnuplot (Debian's gnuplot-nox): the gait diagram of figures 10–11
// (one row per leg, high while the recovery phase is excited) and bus utilisation.
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "hannibal/launcher/gnuplot.hpp"
#include "hannibal/launcher/launch.hpp"

namespace hannibal::launcher {

bool gnuplot_available() {
  return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

void require_gnuplot() {
  if (!gnuplot_available())
    throw std::runtime_error("gnuplot is not installed (scripts/bootstrap installs gnuplot-nox)");
}

std::string gnuplot_quote(const std::filesystem::path& p) {
  return "'" + p.string() + "'";
}

void run_gnuplot(const std::filesystem::path& script) {
  const std::string cmd = "gnuplot " + gnuplot_quote(script) + " >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error("gnuplot failed on " + script.string());
}

std::vector<std::filesystem::path> draw_report(const std::filesystem::path& run_dir) {
  require_gnuplot();
  const std::filesystem::path plots = run_dir / "plots";
  std::filesystem::create_directories(plots);
  std::vector<std::filesystem::path> written;

  const Table tel = read_csv(run_dir / "telemetry.csv");
  if (tel.size() == 0) throw std::runtime_error(run_dir.string() + "/telemetry.csv has no rows");
  {
    // Figure 10 lists the legs front to rear, right side first.
    const std::vector<std::string> order = {"R1", "R2", "R3", "L1", "L2", "L3"};
    std::ostringstream gp;
    const auto png = plots / "gait.png";
    gp << "set terminal pngcairo size 1200,500 font 'sans,10'\nset output " << gnuplot_quote(png)
       << "\n";
    gp << "set datafile separator ','\nset key off\nset xlabel 'sim time (s)'\n";
    gp << "set title 'Gait diagram: high while the recovery phase is excited (cf. paper figs. "
          "10-11)'\n";
    gp << "set yrange [-0.5:" << static_cast<double>(order.size()) * 1.5 << "]\nset ytics (";
    for (std::size_t i = 0; i < order.size(); ++i) {
      gp << (i ? ", " : "") << "'" << order[i] << "' "
         << static_cast<double>(order.size() - 1 - i) * 1.5 + 0.4;
    }
    gp << ")\nplot ";
    for (std::size_t i = 0; i < order.size(); ++i) {
      const std::size_t col = tel.index(order[i] + "_recovery") + 1;
      const double offset = static_cast<double>(order.size() - 1 - i) * 1.5;
      gp << (i ? ", \\\n     " : "") << gnuplot_quote(run_dir / "telemetry.csv") << " using 1:($"
         << col << "*0.9+" << offset << ") every ::1 with steps lw 1.5 lc rgb '#1f4e79'";
    }
    gp << "\n";
    const auto script = plots / "gait.gp";
    std::ofstream(script) << gp.str();
    run_gnuplot(script);
    written.push_back(png);
  }
  const auto bus_csv = run_dir / "bus_utilization.csv";
  if (std::filesystem::exists(bus_csv) && read_csv(bus_csv).size() > 0) {
    std::ostringstream gp;
    const auto png = plots / "bus.png";
    gp << "set terminal pngcairo size 1200,400 font 'sans,10'\nset output " << gnuplot_quote(png)
       << "\n";
    gp << "set datafile separator ','\nset key top left\nset xlabel 'sim time (s)'\nset ylabel "
          "'bus utilisation'\n";
    gp << "set yrange [0:*]\nset title 'I2C bus utilisation per window'\n";
    gp << "plot " << gnuplot_quote(bus_csv)
       << " using 1:2 every ::1 with steps lw 1.5 title 'utilisation'\n";
    const auto script = plots / "bus.gp";
    std::ofstream(script) << gp.str();
    run_gnuplot(script);
    written.push_back(png);
  }
  return written;
}

}  // namespace hannibal::launcher
