#include "harness/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "core/fs.hpp"
#include "harness/collect.hpp"
#include "harness/labels.hpp"
#include "harness/tables.hpp"

namespace pcb {

std::vector<PlotData> build_plots(const Plan& plan, const std::vector<RunRecord>& records) {
    std::vector<PlotData> out;
    for (const auto& spec : plan.plots) {
        PlotData d;
        d.spec = &spec;
        std::vector<std::string> xs;
        // (panel, series, x) -> values
        std::map<std::tuple<size_t, size_t, size_t>, std::vector<double>> groups;
        for (const auto& r : records) {
            if (!r.ok() || !passes(spec.where, r)) continue;
            const std::optional<double> y = record_value(r, spec.y);
            const std::string x = axis_text(r.axes, spec.x);
            if (!y || std::isnan(*y) || x.empty()) continue;
            std::string series;
            for (const auto& s : spec.series)
                series += (series.empty() ? "" : " + ") + axis_text(r.axes, s);
            const size_t panel =
                index_of(d.panels, spec.split ? axis_text(r.axes, *spec.split) : "");
            const size_t ser = index_of(d.series, series);
            groups[{panel, ser, index_of(xs, x)}].push_back(*y * spec.scale);
        }
        d.numeric_x = !xs.empty();
        std::vector<double> xnum(xs.size());
        for (size_t i = 0; i < xs.size(); ++i)
            d.numeric_x = d.numeric_x && text_number(xs[i], xnum[i]);
        std::vector<size_t> order(xs.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        if (d.numeric_x)
            std::stable_sort(order.begin(), order.end(),
                             [&](size_t a, size_t b) { return xnum[a] < xnum[b]; });
        for (size_t p = 0; p < d.panels.size(); ++p)
            for (size_t s = 0; s < d.series.size(); ++s)
                for (size_t xi : order) {
                    auto it = groups.find({p, s, xi});
                    if (it == groups.end()) continue;
                    PlotPoint pt{d.panels[p],
                                 d.series[s],
                                 xs[xi],
                                 aggregate(spec.aggregate, it->second),
                                 aggregate("std", it->second),
                                 it->second.size()};
                    const std::string where =
                        spec.file + ": " + (pt.panel.empty() ? "" : pt.panel + ", ") +
                        (pt.series.empty() ? "" : pt.series + ", ") + spec.x + "=" + pt.x;
                    if (!std::isfinite(pt.y))
                        d.skipped.push_back(where + ": " + spec.aggregate + " undefined");
                    else if (spec.logy && pt.y <= 0)
                        d.skipped.push_back(where + ": y not positive on the log axis");
                    else if (spec.logx && d.numeric_x && xnum[xi] <= 0)
                        d.skipped.push_back(where + ": x not positive on the log axis");
                    else
                        d.points.push_back(pt);
                }
        out.push_back(std::move(d));
    }
    return out;
}

std::string render_plot_csv(const PlotData& d) {
    std::ostringstream s;
    s << "panel,series,x,y,spread,n\n";
    for (const auto& p : d.points)
        s << csv_field(p.panel) << "," << csv_field(p.series) << "," << csv_field(p.x) << ","
          << format_number(p.y) << "," << (std::isfinite(p.spread) ? format_number(p.spread) : "")
          << "," << p.n << "\n";
    return s.str();
}

size_t write_plot_data(const std::string& out_dir, const std::vector<PlotData>& plots) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::path(out_dir) / "plots";
    ojson index = ojson::array();
    for (const auto& d : plots) {
        const PlotSpec& s = *d.spec;
        atomic_write_string((dir / (s.file + ".csv")).string(), render_plot_csv(d));
        std::string series_title;
        for (const auto& x : s.series) series_title += (series_title.empty() ? "" : " + ") + x;
        index.push_back({{"file", s.file},
                         {"data", s.file + ".csv"},
                         {"title", s.title},
                         {"type", s.type},
                         {"xlabel", s.xlabel},
                         {"ylabel", s.ylabel},
                         {"logx", s.logx && d.numeric_x},
                         {"logy", s.logy},
                         {"error", s.error},
                         {"numeric_x", d.numeric_x},
                         {"panel_title", s.split ? *s.split : ""},
                         {"series_title", series_title},
                         {"panels", d.panels},
                         {"series", d.series},
                         {"skipped", d.skipped}});
    }
    atomic_write_string((dir / "index.json").string(), ojson({{"plots", index}}).dump(1) + "\n");
    // Plot data of plots the manifest no longer declares goes (the folder is the report's own).
    std::set<std::string> current;
    for (const auto& d : plots) current.insert(d.spec->file + ".csv");
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.path().extension() == ".csv" && !current.count(e.path().filename().string()))
            fs::remove(e.path(), ec);
    return plots.size();
}

}  // namespace pcb
