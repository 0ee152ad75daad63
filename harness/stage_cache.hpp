// Stage-output cache of one `pcbench run`: a cloud stage's, detector's or descriptor's output on
// one view is computed once and handed to every run of the plan that has the same view and the same
// stages up to and including that one (e.g. one GNG network per view for every detector, descriptor
// and keypoint radius of a table). Exact, not approximate: a stage's output depends only on its
// input (the view and the stages before it), its resolved parameters and its seed, which is derived
// from the same two things (harness/identity.hpp, which also makes the keys), so a cached output is
// the output the run would have computed; the record is the same with or without the cache (counts
// replayed; the stage time is the time of the call that computed it).
//
// Lifetime: the runner announces every key its runs will ask for (expect) and releases a run's
// keys when the run ends, so an output lives from its first computation until the last run that
// needs it has finished. Outputs that took under 20 ms to compute are not kept (recomputing is
// as cheap), nor any that would take the cache above its byte budget. Concurrent runs asking for
// the same key wait for one computation.
#pragma once

#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// What one stage made on one view, and what it wrote into the run's record for that view.
struct StageOutput {
    Cloud cloud;                         // cloud stages
    std::optional<Keypoints> keypoints;  // detectors (after the fixed-count protocol); descriptors:
                                         // the keypoints kept (those with a defined row)
    std::optional<Features> features;    // descriptors: one row per kept keypoint
    /// counts "<name>[_b].<stage>" without the view suffix and stage: name -> value
    std::vector<std::pair<std::string, double>> counts;
    double seconds = 0.0;  // the stage's own call(s) on this view
    size_t bytes() const;
};

class StageCache {
public:
    using Ptr = std::shared_ptr<const StageOutput>;
    explicit StageCache(size_t budget_bytes = size_t{2} << 30);

    /// The cached output of `key`, or make() (once, however many threads ask at the same time).
    /// An exception from make() reaches every waiting caller and nothing is kept.
    Ptr get(const std::string& key, const std::function<StageOutput()>& make);
    /// One more run will ask for `key` / a run that asked (or would have) has ended.
    void expect(const std::string& key);
    void release(const std::string& key);

    size_t computed() const;  // make() calls so far
    size_t kept_bytes() const;

    /// A second tier on disk, shared by the worker processes of one sweep (harness/worker.hpp):
    /// an output that took >= 20 ms is also written to `dir`/<sha256 of key>.bin (atomically;
    /// a failed write is ignored), and an output not in memory is read from there before it is
    /// computed. The file holds the output and its counts and seconds, so a record is the same
    /// whichever worker computed it. Files that cannot be read are recomputed.
    void set_disk(std::string dir);
    size_t disk_hits() const;  // outputs read from disk instead of computed
    // The disk file's bytes: harness/outputs.hpp encode_stage_output.

private:
    void forget(const std::string& key);  // drops the value (and the slot when unused); locked
    struct Slot {
        size_t uses = 0;                               // runs still to come or running
        std::optional<std::shared_future<Ptr>> value;  // absent: not computed or not kept
        size_t bytes = 0;
    };
    mutable std::mutex mutex_;
    std::map<std::string, Slot> slots_;
    size_t budget_, bytes_ = 0, computed_ = 0, disk_hits_ = 0;
    std::string disk_;
};

}  // namespace pcb
