#include "metrics/pooling.hpp"

#include <cmath>
#include <limits>

namespace pcb {

namespace {
double total(const std::vector<std::map<std::string, double>>& runs, const std::string& key) {
    double s = 0.0;
    for (const auto& r : runs) {
        auto it = r.find(key);
        if (it != r.end()) s += it->second;
    }
    return s;
}
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
}  // namespace

double pool_mean(const std::vector<std::map<std::string, double>>& runs) {
    const double n = total(runs, "n");
    return n > 0 ? total(runs, "sum") / n : kNan;
}

double pool_std(const std::vector<std::map<std::string, double>>& runs) {
    const double n = total(runs, "n");
    if (!(n > 0)) return kNan;
    const double mean = total(runs, "sum") / n;
    return std::sqrt(std::max(0.0, total(runs, "sumsq") / n - mean * mean));
}

double pool_two_way_mean(const std::vector<std::map<std::string, double>>& runs) {
    const double np = total(runs, "n_p"), ng = total(runs, "n_g");
    if (!(np > 0 && ng > 0)) return kNan;
    return 0.5 * (total(runs, "sum_p") / np + total(runs, "sum_g") / ng);
}

double pool_fscore(const std::vector<std::map<std::string, double>>& runs) {
    const double np = total(runs, "n_p"), ng = total(runs, "n_g");
    if (!(np > 0 && ng > 0)) return kNan;
    const double p = total(runs, "hits_p") / np, r = total(runs, "hits_g") / ng;
    return p + r > 0 ? 2 * p * r / (p + r) : 0.0;
}

PoolFn pool_ratio(std::string num, std::string den) {
    return [num, den](const std::vector<std::map<std::string, double>>& runs) {
        const double d = total(runs, den);
        return d > 0 ? total(runs, num) / d : kNan;
    };
}

double population_std(const std::vector<double>& v) {
    if (v.empty()) return kNan;
    double mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    return std::sqrt(ss / static_cast<double>(v.size()));
}

std::map<std::string, double> moment_stats(const std::vector<double>& v) {
    double sum = 0, sumsq = 0;
    for (double x : v) sum += x, sumsq += x * x;
    return {{"n", static_cast<double>(v.size())}, {"sum", sum}, {"sumsq", sumsq}};
}

}  // namespace pcb
