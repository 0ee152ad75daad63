#include "harness/dataset_cache.hpp"

#include "core/error.hpp"

namespace pcb {

namespace {

DatasetItem make_view(const Run& r, const std::string& item, uint64_t seed) {
    return r.dataset.info->make(r.dataset.params, item, seed);
}

// A pair of two views of a sequence: A is the target, B the source, T_ab = T_world_A⁻¹ T_world_B.
DatasetItem make_pair(const Run& r, const DatasetItem& a, const DatasetItem& b) {
    for (const DatasetItem* v : {&a, &b})
        if (!v->pose)
            throw Error("dataset generator '" + r.dataset.generator + "': item '" + v->id +
                        "' has no pose, so it cannot be paired");
    DatasetItem pair;
    pair.id = r.dataset.item;
    pair.input = a.input;
    pair.gt = a.gt;
    pair.mesh = a.mesh;
    pair.pose = a.pose;
    pair.input_b = std::make_shared<const Cloud>(b.input);
    pair.T_ab = a.pose->inverse() * *b.pose;
    return pair;
}

}  // namespace

DatasetCache::DatasetCache(const std::vector<const Run*>& runs) {
    for (const Run* r : runs)
        for (const auto& k : keys(*r)) ++uses_[k];
}

void DatasetCache::expect(const Run& r) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& k : keys(r)) ++uses_[k];
}

std::shared_ptr<const DatasetItem> DatasetCache::get(const Run& r) {
    if (!r.dataset.is_view_pair())
        return get(key(r.dataset.key, r.data_seed),
                   [&] { return make_view(r, r.dataset.item, r.data_seed); });
    const auto a = get(key(r.dataset.key_a, r.data_seed),
                       [&] { return make_view(r, r.dataset.view_a, r.data_seed); });
    const auto b = get(key(r.dataset.key_b, r.data_seed_b),
                       [&] { return make_view(r, r.dataset.view_b, r.data_seed_b); });
    return std::make_shared<const DatasetItem>(make_pair(r, *a, *b));
}

void DatasetCache::release(const Run& r) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& k : keys(r))
        if (--uses_[k] == 0) items_.erase(k);
}

std::string DatasetCache::key(const std::string& k, uint64_t seed) {
    return k + "#" + std::to_string(seed);
}

std::vector<std::string> DatasetCache::keys(const Run& r) {
    if (!r.dataset.is_view_pair()) return {key(r.dataset.key, r.data_seed)};
    return {key(r.dataset.key_a, r.data_seed), key(r.dataset.key_b, r.data_seed_b)};
}

template <class Make>
DatasetCache::Item DatasetCache::get(const std::string& k, Make make) {
    std::shared_future<Item> f;
    std::promise<Item> p;
    bool build = false;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = items_.find(k);
        if (it == items_.end()) {
            f = p.get_future().share();
            items_.emplace(k, f);
            build = true;
        } else {
            f = it->second;
        }
    }
    if (build) {
        try {
            p.set_value(std::make_shared<const DatasetItem>(make()));
        } catch (...) {
            p.set_exception(std::current_exception());
        }
    }
    return f.get();
}

}  // namespace pcb
