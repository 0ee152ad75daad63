// emd_hist1d_argcn: AR-GCN's "EMD" column, reproduced for comparison with its tables only (it is
// not an EMD between point sets). AR-GCN calls pyemd's emd_samples on the flattened coordinates
// of P and G; emd_samples (pyemd/emd.pyx) histograms both 1-D samples on common bins (numpy
// histogram_bin_edges(concat, range=(min, max), bins='auto'): width = min(Freedman-Diaconis,
// Sturges), or Sturges when the IQR is 0; ceil(range / width) equal bins), normalises each
// histogram to sum 1, and solves the transport between bin centres with cost |c_i - c_j|. For
// equal masses on a line that optimum is sum_i |CDF_P(i) - CDF_G(i)| * bin width.
#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

// numpy.percentile with the default 'linear' interpolation, on sorted data.
double percentile(const std::vector<double>& sorted, double q) {
    const double pos = q / 100.0 * static_cast<double>(sorted.size() - 1);
    const auto lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(lo + 1, sorted.size() - 1);
    return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

// numpy's 'auto' bin count for data spanning [lo, hi].
size_t auto_bins(std::vector<double> all, double lo, double hi) {
    std::sort(all.begin(), all.end());
    const double n = static_cast<double>(all.size());
    const double sturges = (hi - lo) / (std::log2(n) + 1.0);
    const double iqr = percentile(all, 75) - percentile(all, 25);
    const double fd = 2.0 * iqr * std::pow(n, -1.0 / 3.0);
    const double width = fd > 0 ? std::min(fd, sturges) : sturges;
    if (!(width > 0)) return 1;
    return static_cast<size_t>(std::ceil((hi - lo) / width));
}

// numpy.histogram on equal bins over [lo, hi] (last bin closed), normalised to sum 1.
std::vector<double> histogram(const std::vector<double>& v, double lo, double hi, size_t bins) {
    std::vector<double> edges(bins + 1);
    for (size_t i = 0; i <= bins; ++i)  // numpy.linspace
        edges[i] = lo + static_cast<double>(i) * ((hi - lo) / static_cast<double>(bins));
    edges[bins] = hi;
    std::vector<double> h(bins, 0.0);
    const double norm = static_cast<double>(bins) / (hi - lo);
    for (double x : v) {
        auto i = static_cast<ptrdiff_t>((x - lo) * norm);
        i = std::clamp<ptrdiff_t>(i, 0, static_cast<ptrdiff_t>(bins) - 1);
        if (x < edges[i])
            --i;  // numpy's correction for rounding at the edges
        else if (x >= edges[i + 1] && i + 1 < static_cast<ptrdiff_t>(bins))
            ++i;
        h[static_cast<size_t>(i)] += 1.0;
    }
    for (double& x : h) x /= static_cast<double>(v.size());
    return h;
}

std::map<std::string, double> emd_hist1d(const MetricInput& in, const Params&) {
    if (!in.pred || in.pred->empty() || !in.gt || in.gt->empty())
        throw Error("emd_hist1d_argcn: needs non-empty P and G");
    std::vector<double> p, g;
    for (const auto& x : in.pred->points)
        for (int d = 0; d < 3; ++d) p.push_back(x[d]);
    for (const auto& x : in.gt->points)
        for (int d = 0; d < 3; ++d) g.push_back(x[d]);
    const double lo =
        std::min(*std::min_element(p.begin(), p.end()), *std::min_element(g.begin(), g.end()));
    const double hi =
        std::max(*std::max_element(p.begin(), p.end()), *std::max_element(g.begin(), g.end()));
    if (!(hi > lo)) return {{"emd_hist1d_argcn", 0.0}};
    std::vector<double> all = p;
    all.insert(all.end(), g.begin(), g.end());
    const size_t bins = auto_bins(all, lo, hi);
    const auto hp = histogram(p, lo, hi, bins), hg = histogram(g, lo, hi, bins);
    const double width = (hi - lo) / static_cast<double>(bins);
    double cdf = 0, total = 0;
    for (size_t i = 0; i + 1 < bins; ++i) {
        cdf += hp[i] - hg[i];
        total += std::fabs(cdf) * width;
    }
    return {{"emd_hist1d_argcn", total}};
}

PCB_REGISTER_METRIC(
    "emd_hist1d_argcn", emd_hist1d, 1,
    "AR-GCN's 'EMD': pyemd emd_samples on the flattened xyz coordinates (a 1-D histogram "
    "distance, not an EMD between point sets); for reproducing AR-GCN's numbers only",
    params(),
    output("emd_hist1d_argcn", Direction::lower, "cloud units",
           "1-D histogram EMD of coordinates"));

}  // namespace
}  // namespace pcb
