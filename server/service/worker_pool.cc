#include "server/service/worker_pool.h"

#include <exception>
#include <utility>

#include "spdlog/spdlog.h"

namespace potamoi::server {

WorkerPool::WorkerPool(int threads, size_t max_queued) : max_queued_(max_queued) {
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Worker(); });
}

WorkerPool::~WorkerPool() { Stop(); }

bool WorkerPool::TrySubmit(std::function<void()> task, uint64_t key) {
  absl::MutexLock lock(&mu_);
  if (stopping_ || tasks_.size() >= max_queued_) return false;
  tasks_.push_back({key, std::move(task)});
  return true;
}

std::function<void()> WorkerPool::Take(uint64_t key) {
  if (key == 0) return {};
  absl::MutexLock lock(&mu_);
  // A linear scan: the queue is bounded (--prep-queue-size) and small.
  for (auto it = tasks_.begin(); it != tasks_.end(); ++it) {
    if (it->key != key) continue;
    std::function<void()> task = std::move(it->run);
    tasks_.erase(it);
    return task;
  }
  return {};
}

void WorkerPool::Stop() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
}

size_t WorkerPool::queue_depth() const {
  absl::MutexLock lock(&mu_);
  return tasks_.size();
}

void WorkerPool::Worker() {
  auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_ || !tasks_.empty(); };
  while (true) {
    std::function<void()> task;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(&ready));
      if (tasks_.empty()) return;  // stopping and drained
      task = std::move(tasks_.front().run);
      tasks_.pop_front();
    }
    try {
      task();
    } catch (const std::exception& e) {
      spdlog::error("worker pool: task threw: {}", e.what());
    } catch (...) {
      spdlog::error("worker pool: task threw a non-exception");
    }
  }
}

}  // namespace potamoi::server
