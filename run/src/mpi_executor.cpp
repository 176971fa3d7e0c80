#include "demcal/run/mpi_executor.hpp"

#include <algorithm>
#include <chrono>
#include <iostream>
#include <numeric>
#include <stdexcept>
#include <string>

#include "demcal/run/messages.hpp"
#include "demcal/run/mpi_world.hpp"
#include "demcal/run/stop_signal.hpp"

namespace demcal::run {

int SlotLayout::total() const {
  return std::accumulate(slots.begin(), slots.end(), 0);
}

int SlotLayout::first_remote(int rank) const {
  int first = 0;
  for (int r = 1; r < rank; ++r) {
    first += slots[static_cast<std::size_t>(r)];
  }
  return first;
}

std::vector<std::pair<int, int>> SlotLayout::remote_slots() const {
  std::vector<std::pair<int, int>> out;
  for (int r = 1; r < static_cast<int>(slots.size()); ++r) {
    for (int s = 0; s < slots[static_cast<std::size_t>(r)]; ++s) {
      out.emplace_back(first_remote(r) + s, r);
    }
  }
  return out;
}

int slots_of_this_rank(int threads) {
  if (threads > 0) {
    return threads;
  }
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  return std::max(1, hw / std::max(1, mpi::local_size()));
}

Executor remote_executor(int g, int r, RunStore& store) {
  return [g, r, &store](std::size_t index, TestJob job) {
    mpi::send(r, job_tag(g), encode(JobMessage{index, std::move(job)}));
    for (;;) {
      ReplyChannel reply = decode_reply(mpi::receive(r, reply_tag(g)), r);
      if (auto* c = std::get_if<CheckpointMessage>(&reply)) {
        store.checkpoint(std::move(c->record));
        continue;
      }
      return std::move(std::get<ResultMessage>(reply).outcome);
    }
  };
}

void ForwardSink::checkpoint(records::TestRecord rec) {
  mpi::send(0, reply_tag(slot_), encode(CheckpointMessage{std::move(rec)}));
}

HaltRelay::HaltRelay(const SlotLayout& layout) : layout_(layout) {
  if (mpi::size() <= 1) {
    return;
  }
  monitor_ = std::thread([this] {
    auto tell = [](bool halt) {
      for (int r = 1; r < mpi::size(); ++r) {
        mpi::send(r, kHaltTag, encode(HaltMessage{halt}));
      }
    };
    while (!done_.load()) {
      if (stop_requested()) {
        return tell(true);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    tell(false);
  });
}

void HaltRelay::close() {
  if (closed_) {
    return;
  }
  closed_ = true;
  done_.store(true);
  if (monitor_.joinable()) {
    monitor_.join();
  }
  for (const auto& [g, r] : layout_.remote_slots()) {
    mpi::send(r, job_tag(g), encode(StopMessage{}));
  }
}

HaltRelay::~HaltRelay() {
  done_.store(true);
  if (monitor_.joinable()) {
    monitor_.join();
  }
}

namespace {

[[noreturn]] void fail_rank(const std::exception& e) {
  std::cerr << "demcal: error: MPI rank " << mpi::rank() << ": " << e.what() << std::endl;
  mpi::abort(1);
}

}  // namespace

void serve_slots(const SlotLayout& layout, std::size_t tests, const SlotWork& work) {
  auto serve = [&](int g) {
    try {
      for (;;) {
        JobChannel message = decode_job(mpi::receive(0, job_tag(g)), 0);
        if (std::holds_alternative<StopMessage>(message)) {
          return;
        }
        JobMessage& job = std::get<JobMessage>(message);
        if (job.index >= tests) {
          throw std::runtime_error("job for test " + std::to_string(job.index));
        }
        ForwardSink sink(g);
        ResultMessage reply{work(job.index, std::move(job.job), sink)};
        mpi::send(0, reply_tag(g), encode(reply));
      }
    } catch (const std::exception& e) {
      fail_rank(e);
    }
  };
  std::thread watcher([] {
    try {
      if (decode_halt(mpi::receive(0, kHaltTag), 0).halt) {
        request_stop();
      }
    } catch (const std::exception& e) {
      fail_rank(e);
    }
  });
  std::vector<std::thread> pool;
  const int first = layout.first_remote(mpi::rank());
  for (int s = 0; s < layout.slots[static_cast<std::size_t>(mpi::rank())]; ++s) {
    pool.emplace_back(serve, first + s);
  }
  for (auto& t : pool) {
    t.join();
  }
  watcher.join();
}

}  // namespace demcal::run
