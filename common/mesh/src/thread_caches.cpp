#include "thread_caches.hpp"

#include <memory>

namespace telemill::mesh {

constinit thread_local ThreadCaches* t_caches = nullptr;

namespace {

// Owns a thread's caches and frees them when the thread ends.
struct CacheOwner {
  std::unique_ptr<ThreadCaches> caches{std::make_unique<ThreadCaches>()};
  CacheOwner() { t_caches = caches.get(); }
  ~CacheOwner() { t_caches = nullptr; }
  CacheOwner(const CacheOwner&) = delete;
  CacheOwner& operator=(const CacheOwner&) = delete;
};

}  // namespace

ThreadCaches& make_thread_caches() noexcept {
  // Function-local: only a thread that queries constructs it, and with it
  // registers the destructor that frees its caches.
  thread_local const CacheOwner owner;
  return *owner.caches;
}

}  // namespace telemill::mesh
