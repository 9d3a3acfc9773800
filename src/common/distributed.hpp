#pragma once

// How the planner's work is split over the processes of a ProcessGroup (docs/scaling.md): the
// library's internals only. Every function here that takes a group is collective over it: each
// process calls it at the same point with the same arguments (but its own share of the
// results), or none does. With a null group or a group of one, each is a no-op.

#include <Eigen/Core>
#include <cstddef>
#include <cstring>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/common/process_group.hpp"

namespace dloplan::detail {

// Values as their bytes: a message between processes of the same program and machine type,
// so no conversion. Bit-exact, which the byte-identical plans need.
class ByteWriter {
 public:
  template <class T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::byte*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void put(const double* values, std::size_t count) {
    if (count == 0) return;  // values may be null then
    const auto* p = reinterpret_cast<const std::byte*>(values);
    bytes_.insert(bytes_.end(), p, p + count * sizeof(double));
  }
  void put(const Eigen::VectorXd& v) {
    put(static_cast<long long>(v.size()));
    put(v.data(), static_cast<std::size_t>(v.size()));
  }
  void put(const std::vector<double>& v) {
    put(static_cast<long long>(v.size()));
    put(v.data(), v.size());
  }
  void put(const std::string& text) {
    put(static_cast<long long>(text.size()));
    const auto* p = reinterpret_cast<const std::byte*>(text.data());
    bytes_.insert(bytes_.end(), p, p + text.size());
  }
  // Every field of a struct with a field list (common/fields.hpp), in its order.
  template <class Fields>
  void putFields(const Fields& fields) {
    ByteWriter& out = *this;
    Fields::fields(fields, [&out](const char* /*name*/, const auto& value) { out.put(value); });
  }
  [[nodiscard]] const std::vector<std::byte>& bytes() const { return bytes_; }

 private:
  std::vector<std::byte> bytes_;
};

class ByteReader {
 public:
  explicit ByteReader(const std::vector<std::byte>& bytes) : bytes_(bytes) {}
  template <class T>
  void get(T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    take(&value, sizeof(T));
  }
  void get(double* values, std::size_t count) { take(values, count * sizeof(double)); }
  void get(Eigen::VectorXd& v) {
    v.resize(static_cast<Eigen::Index>(length()));
    get(v.data(), static_cast<std::size_t>(v.size()));
  }
  void get(std::vector<double>& v) {
    v.resize(length());
    get(v.data(), v.size());
  }
  void get(std::string& text) {
    text.resize(length());
    take(text.data(), text.size());
  }
  template <class Fields>
  void getFields(Fields& fields) {
    ByteReader& in = *this;
    Fields::fields(fields, [&in](const char* /*name*/, auto& value) { in.get(value); });
  }
  [[nodiscard]] bool done() const { return used_ == bytes_.size(); }

 private:
  std::size_t length() {
    long long n = 0;
    get(n);
    DLOPLAN_ASSERT(n >= 0, "a message's length is negative");
    return static_cast<std::size_t>(n);
  }
  void take(void* out, std::size_t size) {
    DLOPLAN_ASSERT(used_ + size <= bytes_.size(), "a message from another process is shorter than expected");
    if (size == 0) return;  // an empty vector's data() may be null, which memcpy must not get
    std::memcpy(out, bytes_.data() + used_, size);
    used_ += size;
  }
  const std::vector<std::byte>& bytes_;
  std::size_t used_ = 0;
};

// A contiguous block [begin, end) of count items.
struct Share {
  int begin = 0;
  int end = 0;
};
// Rank `rank`'s block of [0, count) out of `size` (the first count % size get one more).
Share shareOf(int count, int rank, int size);
// This process's block of [0, count) in `group`; all of it when alone (null or one process).
Share localShare(int count, const ProcessGroup* group);

// Every process's bytes, in rank order, on every process (MPI_Allgatherv).
std::vector<std::vector<std::byte>> allGather(const ProcessGroup& group, const std::vector<std::byte>& mine);
// The largest value any process of `group` gives; `value` when alone. Decisions that depend on
// a clock or a signal (stop or go on) go through it, so that every process takes the same
// branch.
int agree(int value, const ProcessGroup* group);

// items[share] were computed here (share = localShare(items.size(), group)); afterwards every
// process of `group` has all of them, as if it had computed them itself. `pack(writer, item)`
// writes one item, `unpack(reader, item)` reads it back bit-exact.
template <class T, class Pack, class Unpack>
void shareResults(const ProcessGroup* group, std::vector<T>& items, const Share& share, Pack&& pack,
                  Unpack&& unpack) {
  if (group == nullptr || !group->distributed()) return;
  ByteWriter out;
  for (int i = share.begin; i < share.end; ++i) pack(out, items[static_cast<std::size_t>(i)]);
  const std::vector<std::vector<std::byte>> all = allGather(*group, out.bytes());
  const int count = static_cast<int>(items.size());
  for (int r = 0; r < group->size(); ++r) {
    if (r == group->rank()) continue;
    ByteReader in(all[static_cast<std::size_t>(r)]);
    const Share theirs = shareOf(count, r, group->size());
    for (int i = theirs.begin; i < theirs.end; ++i) unpack(in, items[static_cast<std::size_t>(i)]);
    DLOPLAN_ASSERT(in.done(), "a message from another process is longer than expected");
  }
}

// Stop notices for a stage in which the processes do not meet (each runs its own sequences):
// the first process that has to stop (a signal, the time limit) tells the others, which stop
// at their next check instead of running on to the end of the stage. finish() is collective
// and says whether any process stopped.
class StopNotices {
 public:
  explicit StopNotices(const ProcessGroup& group);
  StopNotices(const StopNotices&) = delete;
  StopNotices& operator=(const StopNotices&) = delete;
  StopNotices(StopNotices&&) = delete;
  StopNotices& operator=(StopNotices&&) = delete;
  ~StopNotices();

  // Whether another process said it stopped (cheap: MPI_Test).
  bool peerStopped();
  // Tells every other process that this one stopped (once).
  void announce();
  // Collective: drains the notices and says whether any process stopped.
  bool finish();

 private:
  struct State;
  const ProcessGroup& group_;
  std::unique_ptr<State> state_;
};

}  // namespace dloplan::detail
