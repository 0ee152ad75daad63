// A bounded, thread-safe memo: the value of a key is made once and shared, at most `capacity`
// values are kept (the least recently asked for is dropped first), and concurrent askers of one
// key wait for a single make(). An exception from make() reaches every waiting asker and
// nothing is kept, so the next ask tries again. Values are handed out as shared pointers: one
// that is dropped lives on while someone still holds it. The one cache utility of the project
// for loaded files and built scenes (datasets/catalogue, datasets/loaders, datasets/scene, ...).
#pragma once

#include <cstddef>
#include <functional>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>

namespace pcb {

template <class Key, class Value>
class Memo {
public:
    using Ptr = std::shared_ptr<const Value>;
    explicit Memo(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

    /// The value of `key`, made by make() when it is not kept.
    Ptr get(const Key& key, const std::function<Value()>& make) {
        return get_shared(key, [&] { return std::make_shared<const Value>(make()); });
    }

    /// Same, for values that must not move once built (make() allocates them itself, e.g. a
    /// scene whose ray caster points into its mesh).
    Ptr get_shared(const Key& key, const std::function<Ptr()>& make) {
        std::unique_lock<std::mutex> lock(mutex_);
        if (auto it = slots_.find(key); it != slots_.end()) {
            order_.splice(order_.begin(), order_, it->second.age);  // most recent first
            const std::shared_future<Ptr> value = it->second.value;
            lock.unlock();
            return value.get();  // made, or being made by another asker
        }
        std::promise<Ptr> promise;
        const std::shared_future<Ptr> value = promise.get_future().share();
        const size_t id = ++made_;
        order_.push_front(key);
        slots_.emplace(key, Slot{value, order_.begin(), id});
        while (slots_.size() > capacity_) {
            slots_.erase(order_.back());
            order_.pop_back();
        }
        lock.unlock();
        try {
            promise.set_value(make());
        } catch (...) {
            promise.set_exception(std::current_exception());
            lock.lock();
            // Forget the failure (unless the slot was dropped and made again meanwhile).
            if (auto it = slots_.find(key); it != slots_.end() && it->second.id == id) {
                order_.erase(it->second.age);
                slots_.erase(it);
            }
            throw;
        }
        return value.get();
    }

    /// make() calls so far (for tests).
    size_t made() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return made_;
    }

private:
    struct Slot {
        std::shared_future<Ptr> value;
        typename std::list<Key>::iterator age;
        size_t id;  // which make() filled it
    };

    const size_t capacity_;
    mutable std::mutex mutex_;
    std::map<Key, Slot> slots_;
    std::list<Key> order_;  // keys kept, most recently asked for first
    size_t made_ = 0;
};

}  // namespace pcb
