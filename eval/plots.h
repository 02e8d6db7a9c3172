#pragma once
// Plots of an evaluation (gnuplot, pngcairo): per grid factor, the error per axis
// against the factor's levels for every method; the sigma's reliability (observed vs
// expected coverage per axis, for the methods that report a sigma); and a contact sheet
// of sample pairs with the true and the segmented outlines (OpenCV).
#include <string>
#include <vector>

#include "eval/evaluate.h"
#include "eval/sweep.h"

namespace stepover::eval {

struct PlotOptions {
  std::string gnuplot = "gnuplot";  // the gnuplot executable
  int contact_columns = 4;          // tiles per row of the contact sheet
  int tile_width = 320;             // pixels per tile (height keeps the aspect)
  void Check() const;
};

// Writes OUT/plots/*.png (+ the .dat and .gp they come from) and OUT/contact_sheet.png;
// returns the PNGs written, relative to OUT. A missing gnuplot is a warning on stderr
// (the error plots are then skipped), not an error.
std::vector<std::string> WritePlots(const Sweep& sweep, const EvalResult& result, const std::string& out_dir,
                                    const PlotOptions& options = {});

// The contact sheet alone: tiles of the samples, true outline green, methods' in
// red / blue / ..., labels on each tile.
cv::Mat ContactSheet(const std::vector<ContactSample>& samples, const PlotOptions& options = {});

}  // namespace stepover::eval
