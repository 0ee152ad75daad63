// Dataset items of one process: each single view is built once and shared by every run that
// uses it, pairs of views included; an item is dropped when no run of this process needs it any
// more. Concurrent runs asking for the same item wait for one build.
#pragma once

#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "harness/plan.hpp"

namespace pcb {

class DatasetCache {
public:
    /// `runs`: every run that will ask (their items are kept until the last of them releases).
    explicit DatasetCache(const std::vector<const Run*>& runs);
    /// The run's item: its single view, or its pair of views (A the target, B the source, T_ab
    /// = T_world_A^-1 T_world_B).
    std::shared_ptr<const DatasetItem> get(const Run& r);
    /// One more run will ask (a worker process learns its runs one group at a time).
    void expect(const Run& r);
    /// The run has ended: its views are dropped when no other run needs them.
    void release(const Run& r);

private:
    using Item = std::shared_ptr<const DatasetItem>;
    static std::string key(const std::string& k, uint64_t seed);
    static std::vector<std::string> keys(const Run& r);
    template <class Make>
    Item get(const std::string& k, Make make);
    std::mutex mutex_;
    std::map<std::string, size_t> uses_;
    std::map<std::string, std::shared_future<Item>> items_;
};

}  // namespace pcb
