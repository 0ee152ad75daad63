#include "harness/pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <set>

#include "core/error.hpp"
#include "core/process.hpp"
#include "core/stopwatch.hpp"
#include "harness/identity.hpp"
#include "harness/stage_cache.hpp"
#include "metrics/cache.hpp"
#include "metrics/keypoint_select.hpp"

namespace pcb {

namespace {

// One view's state along the chain.
struct ViewState {
    Cloud cloud;
    std::optional<Keypoints> keypoints;
    std::optional<Features> features;
    View view() const {
        return {&cloud, keypoints ? &*keypoints : nullptr, features ? &*features : nullptr};
    }
};

// The fixed-count protocol (docs/metrics.md) on a detector's output, from its `keypoints`,
// `keypoint_order` and `keypoint_padding` parameters (registry fixed_count_params()); without
// padding, `keypoints` is a cap: the selection among fewer detections is all of them, in order.
// Its counts go into `counts` by name only (the caller adds the view suffix and the stage).
Keypoints fixed_count(const StageConfig& s, Keypoints detected, const Cloud& cloud, uint64_t seed,
                      std::vector<std::pair<std::string, double>>& counts) {
    const int64_t k = s.params.integer("keypoints");
    counts.emplace_back("keypoints_detected", static_cast<double>(detected.size()));
    for (const size_t n : {detected.source_index.size(), detected.response.size()})
        if (n != 0 && n != detected.size())
            throw Error("the detector returned " + std::to_string(detected.size()) +
                        " keypoints with " + std::to_string(n) +
                        " source indices or responses (expected one each, or none)");
    if (k == 0) return detected;
    size_t want = static_cast<size_t>(k);
    if (!s.params.boolean("keypoint_padding")) want = std::min(want, detected.size());
    FixedCount fc =
        select_fixed_count(detected, cloud, want, seed, s.params.str("keypoint_order") == "random");
    counts.emplace_back("keypoints_padded", static_cast<double>(fc.padded));
    return std::move(fc.keypoints);
}

// Keypoints whose descriptor row has a non-finite value are dropped, with their row.
void drop_undefined(Keypoints& kp, Features& f) {
    Keypoints keep_kp;
    Features keep_f{f.descriptor, f.dim, {}};
    for (size_t i = 0; i < kp.size(); ++i) {
        const float* row = f.row(i);
        bool finite = true;
        for (int j = 0; j < f.dim && finite; ++j) finite = std::isfinite(row[j]);
        if (!finite) continue;
        keep_kp.points.push_back(kp.points[i]);
        if (!kp.source_index.empty()) keep_kp.source_index.push_back(kp.source_index[i]);
        if (!kp.response.empty()) keep_kp.response.push_back(kp.response[i]);
        keep_f.data.insert(keep_f.data.end(), row, row + f.dim);
    }
    kp = std::move(keep_kp);
    f = std::move(keep_f);
}

class Chain {
public:
    Chain(const Run& run, const DatasetItem& item, int threads, RunRecord& record,
          StageCache* cache)
        : run_(run), item_(item), threads_(threads), record_(record), cache_(cache) {
        a_.cloud = item.input;
        if (item.is_pair()) b_.cloud = *item.input_b;
        // A view pair's B has its own data seed; an intrinsic pair's B (one item) derives one.
        seed_b_ = view_b_seed(run);
    }

    void stage(const StageConfig& s) {
        const auto t0 = Clock::now();
        chain_before_ = chain_key_;
        chain_key_ += stage_chain_entry(s);
        cached_s_ = -1.0;
        try {
            switch (s.info->kind()) {
                case StageKind::filter:
                case StageKind::upsampler:
                    cloud_stage(s);
                    break;
                case StageKind::detector:
                    detect(s);
                    break;
                case StageKind::descriptor:
                    describe(s);
                    break;
                case StageKind::aligner:
                    align(s);
                    break;
            }
        } catch (const ProcessError& e) {  // keeps its type: the runner records the process
            throw e.with_prefix("stage '" + s.stage + "' (" + s.method + "): ");
        } catch (const std::exception& e) {
            throw Error("stage '" + s.stage + "' (" + s.method + "): " + e.what());
        }
        // A cloud stage, detector or descriptor reports its own calls' time (also when the output
        // came from the stage cache); an aligner the whole stage.
        stage_time_s[s.stage] = cached_s_ >= 0.0 ? cached_s_ : seconds_since(t0);
        record_.timings_s.set(s.stage, stage_time_s[s.stage]);
    }

    bool pair() const { return item_.is_pair(); }
    /// The chain's outputs (moved out: call once, after the last stage).
    ChainOutputs take() {
        ChainOutputs out;
        out.pred = std::move(a_.cloud);
        out.kp_a = std::move(a_.keypoints);
        if (pair()) {
            out.cloud_b = std::move(b_.cloud);
            out.kp_b = std::move(b_.keypoints);
        }
        out.alignment = std::move(alignment_);
        out.stage_time_s = std::move(stage_time_s);
        return out;
    }
    std::map<std::string, double> stage_time_s;

private:
    // A stage's seed depends on its view's data and on the stages up to it, not on the stages
    // after it (identity.hpp): runs that differ only later (another detector, another aligner)
    // see the same filter output, e.g. one GNG network per view for every detector of a table.
    uint64_t view_seed(bool view_b) const { return view_b ? seed_b_ : run_.data_seed; }
    Context context(bool view_b) const {
        return Context{stage_seed(view_seed(view_b), chain_key_), threads_};
    }
    std::vector<ViewState*> views() { return pair() ? std::vector{&a_, &b_} : std::vector{&a_}; }
    static std::string suffix(bool view_b) { return view_b ? "_b" : ""; }
    // A stage's own counters (Context::counts, or a cached StageOutput's) as
    // counts."<name>[_b].<stage>".
    template <class Counts>
    void copy_counts(const Counts& counts, const StageConfig& s, bool view_b) {
        for (const auto& [name, value] : counts)
            record_.counts.set(name + suffix(view_b) + "." + s.stage, value);
    }
    void copy_counts(const Context& ctx, const StageConfig& s, bool view_b) {
        copy_counts(ctx.counts, s, view_b);
    }

    // One view's output of a cloud stage or detector: from the stage cache when the plan has one
    // (the same view and stages up to this one give the same output), else computed; its counts
    // are written to the record as the stage would have, and its time added to the stage's.
    StageCache::Ptr on_view(const StageConfig& s, bool vb,
                            const std::function<StageOutput()>& make) {
        StageCache::Ptr out = cache_ ? cache_->get(stage_cache_key(view_seed(vb), chain_key_), make)
                                     : std::make_shared<const StageOutput>(make());
        copy_counts(out->counts, s, vb);
        cached_s_ = std::max(0.0, cached_s_) + out->seconds;
        return out;
    }
    static void keep_counts(const Context& ctx, StageOutput& o) {
        for (const auto& [name, value] : ctx.counts) o.counts.emplace_back(name, value);
    }

    void cloud_stage(const StageConfig& s) {
        auto stage = s.info->make_cloud_stage(s.params);
        for (ViewState* v : views()) {
            const bool vb = v == &b_;
            const StageCache::Ptr out = on_view(s, vb, [&] {
                StageOutput o;
                Context ctx = context(vb);
                const auto t0 = Clock::now();
                o.cloud = stage->apply(v->cloud, ctx);
                o.seconds = seconds_since(t0);
                keep_counts(ctx, o);
                o.cloud.check("stage '" + s.stage + "' (" + s.method + ") output" +
                              (vb ? " for view B" : ""));
                return o;
            });
            v->cloud = out->cloud;
            record_.counts.set((vb ? "points_b." : "points.") + s.stage,
                               static_cast<double>(v->cloud.size()));
        }
    }

    // A cached output of the wrong kind (a key collision or a bug, never expected) is an error
    // naming the stage, not a read of an empty optional.
    static void expect_output(bool ok, const StageConfig& s, const char* what) {
        if (!ok)
            throw Error("stage '" + s.stage + "' (" + s.method + "): its cached output has no " +
                        what + " (internal error: please report)");
    }

    void detect(const StageConfig& s) {
        auto detector = s.info->make_detector(s.params);
        // A seed-free detector's detections are shared by every fixed-count setting (one more
        // cache tier, before the protocol); the record is the same either way.
        const bool share = cache_ && s.info->seed_free;
        for (ViewState* v : views()) {
            const bool vb = v == &b_;
            const auto detections = [&] {
                StageOutput o;
                Context ctx = context(vb);
                const auto t0 = Clock::now();
                o.keypoints = detector->detect(v->cloud, ctx);
                o.seconds = seconds_since(t0);
                keep_counts(ctx, o);
                return o;
            };
            const StageCache::Ptr out = on_view(s, vb, [&] {
                StageOutput o;
                if (share) {
                    const StageCache::Ptr d = cache_->get(
                        detection_cache_key(view_seed(vb), chain_before_, s), detections);
                    expect_output(d->keypoints.has_value(), s, "detections");
                    o.seconds = d->seconds;
                    o.counts = d->counts;
                    o.keypoints = *d->keypoints;
                } else {
                    o = detections();
                }
                o.keypoints = fixed_count(s, std::move(*o.keypoints), v->cloud,
                                          fixed_count_seed(view_seed(vb), chain_key_), o.counts);
                return o;
            });
            expect_output(out->keypoints.has_value(), s, "keypoints");
            v->keypoints = *out->keypoints;
            record_.counts.set("keypoints" + suffix(vb) + "." + s.stage,
                               static_cast<double>(v->keypoints->size()));
        }
    }

    // A descriptor's rows and the keypoints it kept are cached as a detector's keypoints are (a
    // sweep over the aligner's parameters describes each view once).
    void describe(const StageConfig& s) {
        auto descriptor = s.info->make_descriptor(s.params);
        for (ViewState* v : views()) {
            const bool vb = v == &b_;
            if (!v->keypoints) throw Error("a descriptor stage needs a detector stage before it");
            const StageCache::Ptr out = on_view(s, vb, [&] {
                StageOutput o;
                Context ctx = context(vb);
                const auto t0 = Clock::now();
                Features f = descriptor->describe(v->cloud, *v->keypoints, ctx);
                o.seconds = seconds_since(t0);
                keep_counts(ctx, o);
                if (f.dim <= 0 ||
                    f.data.size() != v->keypoints->size() * static_cast<size_t>(f.dim))
                    throw Error("the descriptor returned " + std::to_string(f.data.size()) +
                                " values of dim " + std::to_string(f.dim) + " for " +
                                std::to_string(v->keypoints->size()) + " keypoints");
                Keypoints kept = *v->keypoints;
                drop_undefined(kept, f);
                o.counts.emplace_back("keypoints_dropped",
                                      static_cast<double>(v->keypoints->size() - kept.size()));
                o.keypoints = std::move(kept);
                o.features = std::move(f);
                return o;
            });
            expect_output(out->keypoints.has_value() && out->features.has_value(), s,
                          "keypoints and features");
            v->keypoints = *out->keypoints;
            v->features = *out->features;
        }
    }

    void align(const StageConfig& s) {
        if (!pair())
            throw Error(
                "an aligner needs pairs of views (a pair generator such as object_pairs, "
                "or \"pairs\" in the manifest's dataset entry)");
        auto aligner = s.info->make_aligner(s.params);
        // The aligner sees both views: its seed mixes in B's data seed.
        Context ctx{aligner_seed(run_.data_seed, seed_b_, chain_key_), threads_};
        const Pose initial = alignment_ ? alignment_->T_target_source : Pose::Identity();
        alignment_ = aligner->align(b_.view(), a_.view(), initial, ctx);
        // The aligner's statistics go through the counts channel of every stage, first.
        std::vector<std::pair<std::string, double>> counts = {
            {"ransac_iterations", static_cast<double>(alignment_->ransac_iterations)},
            {"inliers", static_cast<double>(alignment_->inliers)},
            {"correspondences", static_cast<double>(alignment_->correspondences)},
            {"converged", alignment_->converged ? 1.0 : 0.0}};
        counts.insert(counts.end(), ctx.counts.begin(), ctx.counts.end());
        copy_counts(counts, s, false);
    }

    const Run& run_;
    const DatasetItem& item_;
    int threads_;
    RunRecord& record_;
    StageCache* cache_;
    double cached_s_ = -1.0;  // this stage's time from its per-view calls (cloud stages, detectors)
    ViewState a_, b_;
    std::optional<Alignment> alignment_;
    uint64_t seed_b_ = 0;
    std::string chain_key_;     // canonical JSON of the stages so far
    std::string chain_before_;  // the chain key before the current stage
};

}  // namespace

std::vector<const MetricSpec*> all_metrics(const Plan& plan, const Run& run) {
    std::vector<const MetricSpec*> out;
    for (const auto& m : plan.metrics)
        if (m.applies_to(run.dataset.label)) out.push_back(&m);
    return out;
}

std::vector<const MetricSpec*> missing_metrics(const Plan& plan, const Run& run,
                                               const RunRecord& record) {
    const std::set<std::string> have(record.metric_entries.begin(), record.metric_entries.end());
    std::vector<const MetricSpec*> out;
    for (const MetricSpec* m : all_metrics(plan, run))
        if (!have.count(metric_entry(*m))) out.push_back(m);
    return out;
}

ChainOutputs run_chain(const Run& run, const DatasetItem& item, int threads, RunRecord& record,
                       StageCache* cache) {
    if (item.is_pair() && !item.T_ab)
        throw Error("dataset item '" + item.id + "' is a pair without its pose T_ab");
    record.counts.set("points_in", static_cast<double>(item.input.size()));
    if (item.is_pair()) record.counts.set("points_in_b", static_cast<double>(item.input_b->size()));
    Chain chain(run, item, threads, record, cache);
    for (const auto& s : run.stages) chain.stage(s);
    ChainOutputs out = chain.take();
    record.counts.set("points_out", static_cast<double>(out.pred.size()));
    if (out.cloud_b) record.counts.set("points_out_b", static_cast<double>(out.cloud_b->size()));
    return out;
}

void score(const Run& run, const DatasetItem& item, const ChainOutputs& out, int threads,
           const std::vector<const MetricSpec*>& metrics, RunRecord& record) {
    MetricInput in;
    in.input = &item.input;
    in.gt = &item.gt;
    in.mesh = item.mesh.get();
    in.seed = run.seed;
    in.threads = threads;
    in.cache = make_metric_cache();
    in.stage_time_s = out.stage_time_s;
    in.pred = &out.pred;
    if (out.kp_a) in.kp_a = &*out.kp_a;
    if (item.is_pair()) {
        if (!out.cloud_b) throw Error("the chain's outputs have no view B for a pair");
        in.cloud_b = &*out.cloud_b;
        in.T_ab = &*item.T_ab;
        if (out.kp_b) in.kp_b = &*out.kp_b;
        // Registration is scored against the item's own source cloud (view B as generated), so
        // that the rms_deviation_m ball is the same for every preprocessing of the same pair.
        in.T_gt = &*item.T_ab;
        in.source = item.input_b.get();
    }
    if (out.alignment) {
        in.T_est = &out.alignment->T_target_source;
        in.alignment = &*out.alignment;
    }
    std::map<std::string, std::map<std::string, double>> pool_stats;
    in.pool_stats = &pool_stats;
    const auto t0 = Clock::now();
    for (const MetricSpec* m : metrics) {
        try {
            for (const auto& [name, value] : m->info->compute(in, m->params))
                record.metrics.set(name, value);
        } catch (const std::exception& e) {
            throw Error("metric '" + m->name + "': " + e.what());
        }
        record.metric_entries.push_back(metric_entry(*m));
    }
    record.timings_s.add("metrics", seconds_since(t0));
    for (const auto& [value, stats] : pool_stats)
        for (const auto& [k, v] : stats) record.pool_stats[value][k] = v;
}

void run_pipeline(const Plan& plan, const Run& run, const DatasetItem& item, int threads,
                  RunRecord& record, StageCache* cache) {
    const ChainOutputs out = run_chain(run, item, threads, record, cache);
    score(run, item, out, threads, all_metrics(plan, run), record);
}

}  // namespace pcb
