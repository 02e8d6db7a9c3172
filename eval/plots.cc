#include "eval/plots.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"

namespace stepover::eval {
namespace fs = std::filesystem;

namespace {

std::string SafeName(const std::string& s) {
  std::string out;
  for (char c : s) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

std::string GnuplotString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

const cv::Scalar kMethodColors[] = {{0, 0, 255}, {255, 128, 0}, {255, 0, 255}, {0, 200, 255}};

// Writes OUT/BASE.gp and runs gnuplot on it; BASE.png joins `written` when it appears
// (else a warning, and gnuplot's stderr stays in BASE.log).
void RunGnuplot(const PlotOptions& options, const fs::path& out, const std::string& base, const std::string& gp,
                std::vector<std::string>* written) {
  const std::string script = (out / (base + ".gp")).string();
  WriteFileAtomic(script, gp);
  const int rc = std::system((options.gnuplot + " '" + script + "' 2> '" + (out / (base + ".log")).string() + "'").c_str());
  if (rc == 0 && fs::exists(out / (base + ".png"))) {
    written->push_back(base + ".png");
    std::error_code ec;
    fs::remove(out / (base + ".log"), ec);
  } else {
    std::fprintf(stderr, "stepover eval: warning: gnuplot failed on %s (see %s.log)\n", script.c_str(), base.c_str());
  }
}

// z with P(|N(0,1)| <= z) = p, by bisection on erf (p in (0, 1)).
double TwoSidedZ(double p) {
  double lo = 0, hi = 10;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erf(mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// The reliability plot (issue 12.4): per method that reports a sigma and per axis, the
// fraction of detected runs with |error| <= z(p) sigma against the nominal p of a
// Gaussian (calibrated: on the diagonal; above: the sigma is too wide; below: too narrow).
void WriteReliabilityPlot(const EvalResult& result, const std::vector<std::string>& methods, const PlotOptions& options,
                          const fs::path& out, const std::string& sweep_name, std::vector<std::string>* written) {
  const std::string base = "plots/reliability";
  std::vector<std::string> with_sigma;
  std::vector<std::array<std::vector<double>, 3>> ratios;  // |e| / sigma per method and axis
  for (const auto& m : methods) {
    std::array<std::vector<double>, 3> r;
    for (const auto& run : result.table.runs)
      if (run.method == m && run.detected)
        for (int a = 0; a < 3; ++a)
          if (std::isfinite(run.sigma_dim[a]) && run.sigma_dim[a] > 0 && std::isfinite(run.meas_dim[a]))
            r[a].push_back(std::abs(run.meas_dim[a] - run.true_dim[a]) / run.sigma_dim[a]);
    if (r[0].empty() && r[1].empty() && r[2].empty()) continue;
    with_sigma.push_back(m);
    ratios.push_back(std::move(r));
  }
  if (with_sigma.empty()) return;
  std::ostringstream dat;
  dat << "# nominal coverage p, z(p)";
  for (const auto& m : with_sigma)
    for (const char* a : kAxes) dat << ", " << m << "_" << a << "_observed";
  dat << "\n";
  for (int k = 1; k <= 99; ++k) {
    const double p = k / 100.0, z = TwoSidedZ(p);
    dat << p << " " << z;
    for (const auto& r : ratios)
      for (int a = 0; a < 3; ++a) {
        const auto& v = r[a];
        const double within = v.empty() ? NAN : std::count_if(v.begin(), v.end(), [&](double x) { return x <= z; }) /
                                                    static_cast<double>(v.size());
        dat << " " << (std::isfinite(within) ? std::to_string(within) : "NaN");
      }
    dat << "\n";
  }
  WriteFileAtomic((out / (base + ".dat")).string(), dat.str());
  std::ostringstream gp;
  gp << "set terminal pngcairo noenhanced size 1500,480 font 'sans,10'\n"
     << "set output '" << (out / (base + ".png")).string() << "'\n"
     << "set datafile missing 'NaN'\n"
     << "set multiplot layout 1,3 title "
     << GnuplotString("Sigma reliability (" + sweep_name + "): fraction of runs with |error| <= z sigma vs the Gaussian's coverage at z (diagonal: calibrated; above: sigma too wide; below: too narrow)")
     << "\n"
     << "set grid\nset key top left\nset xrange [0:1]\nset yrange [0:1]\nset size ratio -1\n"
     << "set xlabel 'expected coverage'\nset ylabel 'observed coverage'\n";
  for (int a = 0; a < 3; ++a) {
    gp << "set title '" << kAxes[a] << "'\nplot x with lines dt 2 lc rgb 'grey' title 'calibrated'";
    for (size_t mi = 0; mi < with_sigma.size(); ++mi)
      gp << ", '" << (out / (base + ".dat")).string() << "' using 1:" << 3 + static_cast<int>(mi) * 3 + a
         << " with lines lw 2 lc " << mi + 1 << " title "
         << GnuplotString(with_sigma[mi] + " (" + std::to_string(ratios[mi][a].size()) + " runs)");
    gp << "\n";
  }
  gp << "unset multiplot\n";
  RunGnuplot(options, out, base, gp.str(), written);
}

}  // namespace

void PlotOptions::Check() const {
  if (contact_columns < 1 || tile_width < 64) throw InputError("", "plot options", "columns >= 1, tile_width >= 64");
}

cv::Mat ContactSheet(const std::vector<ContactSample>& samples, const PlotOptions& options) {
  options.Check();
  if (samples.empty()) return {};
  const cv::Size src = samples.front().left.size();
  const int tw = options.tile_width;
  const int th = static_cast<int>(std::lround(double(tw) * src.height / std::max(1, src.width)));
  const int label_h = 34, legend_h = 28;
  const int cols = std::min<int>(options.contact_columns, static_cast<int>(samples.size()));
  const int rows = static_cast<int>((samples.size() + cols - 1) / cols);
  cv::Mat sheet(rows * (th + label_h) + legend_h, cols * tw, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < samples.size(); ++i) {
    const ContactSample& s = samples[i];
    const int x0 = static_cast<int>(i % cols) * tw, y0 = static_cast<int>(i / cols) * (th + label_h);
    cv::Mat tile;
    cv::resize(s.left, tile, cv::Size(tw, th), 0, 0, cv::INTER_AREA);
    if (tile.channels() == 1) cv::cvtColor(tile, tile, cv::COLOR_GRAY2BGR);
    auto outline = [&](const cv::Mat& mask, const cv::Scalar& color, int thickness) {
      if (mask.empty()) return;
      cv::Mat m;
      cv::resize(mask > 0, m, cv::Size(tw, th), 0, 0, cv::INTER_NEAREST);
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
      cv::drawContours(tile, contours, -1, color, thickness, cv::LINE_AA);
    };
    outline(s.truth_mask, cv::Scalar(0, 200, 0), 2);
    for (size_t j = 0; j < s.method_masks.size(); ++j) outline(s.method_masks[j].second, kMethodColors[j % 4], 1);
    tile.copyTo(sheet(cv::Rect(x0, y0 + label_h, tw, th)));
    // Two label lines: the scene name, then its factor levels.
    const size_t space = s.label.find(' ');
    const std::string l1 = s.label.substr(0, space), l2 = space == std::string::npos ? "" : s.label.substr(space + 1);
    cv::putText(sheet, l1, cv::Point(x0 + 4, y0 + 14), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(sheet, l2, cv::Point(x0 + 4, y0 + 29), cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  // Legend.
  int x = 6;
  const int y = sheet.rows - 9;
  auto legend = [&](const std::string& text, const cv::Scalar& color) {
    cv::line(sheet, cv::Point(x, y - 4), cv::Point(x + 24, y - 4), color, 2, cv::LINE_AA);
    cv::putText(sheet, text, cv::Point(x + 30, y), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    x += 40 + 9 * static_cast<int>(text.size());
  };
  legend("true box (mask_left)", cv::Scalar(0, 200, 0));
  const ContactSample& first = samples.front();
  for (size_t j = 0; j < first.method_masks.size(); ++j)
    legend(first.method_masks[j].first + " segmentation", kMethodColors[j % 4]);
  return sheet;
}

std::vector<std::string> WritePlots(const Sweep& sweep, const EvalResult& result, const std::string& out_dir,
                                    const PlotOptions& options) {
  options.Check();
  std::vector<std::string> written;
  const fs::path out(out_dir);
  MakeDirs((out / "plots").string());
  std::vector<std::string> methods;
  for (const auto& r : result.table.runs)
    if (std::find(methods.begin(), methods.end(), r.method) == methods.end()) methods.push_back(r.method);

  const bool have_gnuplot = std::system((options.gnuplot + " --version > /dev/null 2>&1").c_str()) == 0;
  if (!have_gnuplot) std::fprintf(stderr, "stepover eval: warning: %s not found, error plots skipped\n", options.gnuplot.c_str());
  for (const GridFactor& f : sweep.grid) {
    if (!have_gnuplot || methods.empty()) break;
    const std::string base = "plots/error_vs_" + SafeName(f.name);
    // Data: one row per level; per method and axis the mean and p95 of |error| (mm).
    std::ostringstream dat;
    dat << "# level index, label";
    for (const auto& m : methods)
      for (const char* a : kAxes) dat << ", " << m << "_" << a << "_mean_mm, " << m << "_" << a << "_p95_mm";
    dat << "\n";
    for (size_t i = 0; i < f.levels.size(); ++i) {
      dat << i << " " << GnuplotString(f.levels[i].label);
      for (const auto& m : methods) {
        const GroupStats s = ComputeStats(SelectRuns(result.table, m, f.name, f.levels[i].label));
        for (int a = 0; a < 3; ++a) {
          const double mean = s.axis[a].abs_mean, p95 = s.axis[a].abs_p95;
          dat << " " << (std::isfinite(mean) ? std::to_string(mean) : "NaN") << " "
              << (std::isfinite(p95) ? std::to_string(p95) : "NaN");
        }
      }
      dat << "\n";
    }
    WriteFileAtomic((out / (base + ".dat")).string(), dat.str());
    const int runs_per_level = f.levels.empty() ? 0 : static_cast<int>(result.table.runs.size() / f.levels.size() / std::max<size_t>(1, methods.size()));
    std::ostringstream gp;
    gp << "set terminal pngcairo noenhanced size 1500,480 font 'sans,10'\n"
       << "set output '" << (out / (base + ".png")).string() << "'\n"
       << "set datafile missing 'NaN'\n"
       << "set multiplot layout 1,3 title " << GnuplotString("|error| per axis vs " + f.name + " (" + sweep.name + ", ~" + std::to_string(runs_per_level) + " pairs per level and method; solid mean, dashed p95)") << "\n"
       << "set grid\nset key top left\nset xtics rotate by -30\nset yrange [0:*]\n"
       << "set xrange [-0.5:" << (double(f.levels.size()) - 0.5) << "]\n"
       << "set xlabel " << GnuplotString(f.name + " level") << "\nset ylabel '|error| (mm)'\n";
    for (int a = 0; a < 3; ++a) {
      gp << "set title '" << kAxes[a] << "'\nplot ";
      for (size_t mi = 0; mi < methods.size(); ++mi) {
        const int col = 3 + static_cast<int>(mi) * 6 + a * 2;
        const int lc = static_cast<int>(mi) + 1;
        if (mi) gp << ", ";
        gp << "'" << (out / (base + ".dat")).string() << "' using 1:" << col << ":xtic(2) with linespoints lw 2 lc " << lc
           << " pt 7 title " << GnuplotString(methods[mi] + " mean") << ", '' using 1:" << col + 1
           << " with linespoints lw 1 dt 2 lc " << lc << " pt 6 title " << GnuplotString(methods[mi] + " p95");
      }
      gp << "\n";
    }
    gp << "unset multiplot\n";
    RunGnuplot(options, out, base, gp.str(), &written);
  }
  if (have_gnuplot) WriteReliabilityPlot(result, methods, options, out, sweep.name, &written);
  const cv::Mat sheet = ContactSheet(result.samples, options);
  if (!sheet.empty()) {
    WriteImageAtomic((out / "contact_sheet.png").string(), sheet);
    written.push_back("contact_sheet.png");
  }
  return written;
}

}  // namespace stepover::eval
