// Plot data from a manifest's "plots" (docs/reports.md "Plots"): per plot, the aggregate of its
// y value over the ok runs (that pass its "where") of each (panel, series, x), with the sample
// std as spread and n. `pcbench report` writes each as DIR/plots/<file>.csv and describes every
// plot (title, labels, axes, panel and series order) in DIR/plots/index.json; scripts/plot.py
// only draws them.
#pragma once

#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

struct PlotPoint {
    std::string panel, series, x;
    double y = 0, spread = 0;  // spread: sample std, NaN with fewer than two runs
    size_t n = 0;
};

struct PlotData {
    const PlotSpec* spec = nullptr;
    bool numeric_x = false;                   // every x a number: sorted numerically
    std::vector<std::string> panels, series;  // first-seen order
    std::vector<PlotPoint> points;            // by panel, series, then x
    std::vector<std::string> skipped;         // points that cannot be drawn, and why
};

std::vector<PlotData> build_plots(const Plan& plan, const std::vector<RunRecord>& records);

std::string render_plot_csv(const PlotData& p);

/// Writes DIR/plots/<file>.csv and DIR/plots/index.json (every plot); returns the number written.
size_t write_plot_data(const std::string& out_dir, const std::vector<PlotData>& plots);

}  // namespace pcb
