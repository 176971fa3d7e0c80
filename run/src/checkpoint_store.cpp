#include "demcal/run/checkpoint_store.hpp"

#include "demcal/records/hdf5_io.hpp"

namespace demcal::run {

RunStore::RunStore(records::RunRecord header, std::vector<std::string> order, std::string path)
    : header_(std::move(header)), order_(std::move(order)), path_(std::move(path)) {}

void RunStore::complete(records::TestRecord rec) {
  std::lock_guard<std::mutex> lock(mu_);
  partial_.erase(rec.name);
  done_[rec.name] = std::move(rec);
  write_locked();
}

void RunStore::checkpoint(records::TestRecord rec) {
  std::lock_guard<std::mutex> lock(mu_);
  partial_[rec.name] = std::move(rec);
  write_locked();
  if (hook_) {
    hook_();
  }
}

void RunStore::finish(const std::string& end_time) {
  std::lock_guard<std::mutex> lock(mu_);
  header_.end_time = end_time;
  write_locked();
}

void RunStore::flush() {
  std::lock_guard<std::mutex> lock(mu_);
  write_locked();
}

void RunStore::on_checkpoint(std::function<void()> hook) {
  std::lock_guard<std::mutex> lock(mu_);
  hook_ = std::move(hook);
}

const records::Snapshot* RunStore::find_snapshot_locked(const std::string& name) const {
  for (const auto& [n, rec] : done_) {
    for (const auto& s : rec.snapshots) {
      if (s.name == name) {
        return &s;
      }
    }
  }
  return nullptr;
}

std::optional<records::Snapshot> RunStore::snapshot(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  if (const records::Snapshot* s = find_snapshot_locked(name)) {
    return *s;
  }
  return std::nullopt;
}

bool RunStore::has_snapshot(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  return find_snapshot_locked(name) != nullptr;
}

bool RunStore::completed(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  return done_.count(name) > 0;
}

void RunStore::preload_done(records::TestRecord rec) {
  done_[rec.name] = std::move(rec);
}

void RunStore::write_locked() {
  records::RunRecord run = header_;
  for (const std::string& name : order_) {
    if (auto it = done_.find(name); it != done_.end()) {
      run.tests.push_back(it->second);
    } else if (auto jt = partial_.find(name); jt != partial_.end()) {
      run.tests.push_back(jt->second);
    }
  }
  records::write_run(run, path_);
}

ResumedRun split_resumed(records::RunRecord old) {
  ResumedRun r;
  for (auto& t : old.tests) {
    (t.complete ? r.done : r.partial)[t.name] = std::move(t);
  }
  old.tests.clear();
  r.header = std::move(old);
  return r;
}

}  // namespace demcal::run
