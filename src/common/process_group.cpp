#include "dloplan/common/process_group.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/distributed.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"

#ifndef DLOPLAN_WITH_MPI
#define DLOPLAN_WITH_MPI 0  // CMake defines it: 1 when built with MPI (DLOPLAN_MPI)
#endif
#if DLOPLAN_WITH_MPI
#include <mpi.h>
#endif

namespace dloplan {

namespace {

// The launchers' variables: OpenMPI's mpirun, MPICH's Hydra (PMI) and any PMIx launcher
// (OpenMPI 5, srun). A process that none of them started never touches MPI.
const char* environment(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0' ? value : nullptr;
}

int launcherValue(const char* const* names, int fallback) {
  for (const char* const* n = names; *n != nullptr; ++n) {
    if (const char* value = environment(*n)) return std::atoi(value);
  }
  return fallback;
}

constexpr const char* kSizeVariables[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", nullptr};
constexpr const char* kRankVariables[] = {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK", nullptr};

#if DLOPLAN_WITH_MPI
void check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING] = {};
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw std::runtime_error(
      fmt::format("MPI: {} failed: {}", what, std::string(text, static_cast<std::size_t>(length))));
}
constexpr int kStopTag = 16;
#endif

}  // namespace

class ProcessGroup::Impl {
 public:
#if DLOPLAN_WITH_MPI
  MPI_Comm world = MPI_COMM_NULL;
  MPI_Comm notices = MPI_COMM_NULL;  // the stop notices' own messages, apart from the collectives
  bool finalize = false;             // this group called MPI_Init
#endif
};

ProcessGroup::ProcessGroup() : impl_(std::make_unique<Impl>()) {}

ProcessGroup::~ProcessGroup() {
#if DLOPLAN_WITH_MPI
  if (impl_->notices != MPI_COMM_NULL) MPI_Comm_free(&impl_->notices);
  if (impl_->world != MPI_COMM_NULL) MPI_Comm_free(&impl_->world);
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (impl_->finalize && finalized == 0) MPI_Finalize();
#endif
}

std::unique_ptr<ProcessGroup> ProcessGroup::single() {
  return std::unique_ptr<ProcessGroup>(new ProcessGroup());
}

bool ProcessGroup::launchedByMpirun() {
  return launcherValue(kSizeVariables, 0) > 0 || environment("PMIX_RANK") != nullptr;
}

int ProcessGroup::launcherRank() {
  return launcherValue(kRankVariables, 0);
}

bool ProcessGroup::available() {
  return DLOPLAN_WITH_MPI != 0;
}

std::unique_ptr<ProcessGroup> ProcessGroup::fromEnvironment() {
  std::unique_ptr<ProcessGroup> group = single();
  if (!launchedByMpirun()) return group;
#if DLOPLAN_WITH_MPI
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (initialized == 0) {
    // Only the thread that calls plan() talks to MPI; OpenMP's workers never do.
    int provided = 0;
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    group->impl_->finalize = true;
  }
  check(MPI_Comm_dup(MPI_COMM_WORLD, &group->impl_->world), "MPI_Comm_dup");
  check(MPI_Comm_dup(MPI_COMM_WORLD, &group->impl_->notices), "MPI_Comm_dup");
  MPI_Comm_rank(group->impl_->world, &group->rank_);
  MPI_Comm_size(group->impl_->world, &group->size_);
#else
  if (launcherValue(kSizeVariables, 1) > 1) {
    throw InputError("mpirun",
                     "this dloplan was built without MPI (DLOPLAN_MPI=OFF, or no OpenMPI found), "
                     "so each process would plan alone; run it without mpirun or rebuild with "
                     "libopenmpi-dev");
  }
#endif
  return group;
}

void ProcessGroup::abort(int code) const {
#if DLOPLAN_WITH_MPI
  if (distributed()) MPI_Abort(impl_->world, code);
#endif
  std::exit(code);
}

namespace detail {

Share shareOf(int count, int rank, int size) {
  DLOPLAN_ASSERT(count >= 0 && size >= 1 && rank >= 0 && rank < size, "invalid share");
  const int base = count / size;
  const int extra = count % size;
  Share share;
  share.begin = rank * base + std::min(rank, extra);
  share.end = share.begin + base + (rank < extra ? 1 : 0);
  return share;
}

Share localShare(int count, const ProcessGroup* group) {
  if (group == nullptr || !group->distributed()) return {0, count};
  return shareOf(count, group->rank(), group->size());
}

#if DLOPLAN_WITH_MPI

std::vector<std::vector<std::byte>> allGather(const ProcessGroup& group, const std::vector<std::byte>& mine) {
  if (!group.distributed()) return {mine};  // also a group that never started MPI
  const Stopwatch watch;
  const MPI_Comm comm = group.impl().world;
  const int size = group.size();
  DLOPLAN_ASSERT(mine.size() <= static_cast<std::size_t>(std::numeric_limits<int>::max()),
                 "a message over 2 GB");
  int length = static_cast<int>(mine.size());
  std::vector<int> lengths(static_cast<std::size_t>(size));
  check(MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, comm), "MPI_Allgather");
  std::vector<int> offsets(static_cast<std::size_t>(size));
  long long total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[static_cast<std::size_t>(r)] = static_cast<int>(total);
    total += lengths[static_cast<std::size_t>(r)];
  }
  DLOPLAN_ASSERT(total <= std::numeric_limits<int>::max(), "messages over 2 GB");
  std::vector<std::byte> all(static_cast<std::size_t>(total));
  check(MPI_Allgatherv(mine.data(), length, MPI_BYTE, all.data(), lengths.data(), offsets.data(), MPI_BYTE,
                       comm),
        "MPI_Allgatherv");
  std::vector<std::vector<std::byte>> out(static_cast<std::size_t>(size));
  for (int r = 0; r < size; ++r) {
    const auto begin = all.begin() + offsets[static_cast<std::size_t>(r)];
    out[static_cast<std::size_t>(r)].assign(begin, begin + lengths[static_cast<std::size_t>(r)]);
  }
  ProcessGroup::Traffic& traffic = const_cast<ProcessGroup::Traffic&>(group.traffic());
  traffic.collectives += 2;
  traffic.bytes_received += static_cast<double>(total - length) + 4.0 * (size - 1);
  traffic.seconds += watch.seconds();
  return out;
}

int agree(int value, const ProcessGroup* group) {
  if (group == nullptr || !group->distributed()) return value;
  const Stopwatch watch;
  int result = value;
  check(MPI_Allreduce(&value, &result, 1, MPI_INT, MPI_MAX, group->impl().world), "MPI_Allreduce");
  ProcessGroup::Traffic& traffic = const_cast<ProcessGroup::Traffic&>(group->traffic());
  traffic.collectives += 1;
  traffic.bytes_received += 4.0 * (group->size() - 1);
  traffic.seconds += watch.seconds();
  return result;
}

struct StopNotices::State {
  MPI_Request incoming = MPI_REQUEST_NULL;
  int incoming_value = 0;
  bool heard = false;  // `incoming` matched a notice
  std::vector<MPI_Request> outgoing;
  int outgoing_value = 1;
  bool announced = false;
};

StopNotices::StopNotices(const ProcessGroup& group) : group_(group), state_(std::make_unique<State>()) {
  if (!group_.distributed()) return;
  check(MPI_Irecv(&state_->incoming_value, 1, MPI_INT, MPI_ANY_SOURCE, kStopTag, group_.impl().notices,
                  &state_->incoming),
        "MPI_Irecv");
}

StopNotices::~StopNotices() = default;

bool StopNotices::peerStopped() {
  if (!group_.distributed()) return false;
  if (!state_->heard) {
    int flag = 0;
    check(MPI_Test(&state_->incoming, &flag, MPI_STATUS_IGNORE), "MPI_Test");
    state_->heard = flag != 0;
  }
  return state_->heard;
}

void StopNotices::announce() {
  if (!group_.distributed() || state_->announced) return;
  state_->announced = true;
  for (int r = 0; r < group_.size(); ++r) {
    if (r == group_.rank()) continue;
    MPI_Request request = MPI_REQUEST_NULL;
    check(MPI_Isend(&state_->outgoing_value, 1, MPI_INT, r, kStopTag, group_.impl().notices, &request),
          "MPI_Isend");
    state_->outgoing.push_back(request);
  }
}

bool StopNotices::finish() {
  if (!group_.distributed()) return false;
  // Who announced: each of them sent this process one notice, which must be received here
  // (not left for a later stage).
  std::vector<std::byte> mine(1, std::byte{static_cast<unsigned char>(state_->announced ? 1 : 0)});
  const std::vector<std::vector<std::byte>> all = allGather(group_, mine);
  int expected = 0;
  bool any = false;
  for (int r = 0; r < group_.size(); ++r) {
    const bool announced = all[static_cast<std::size_t>(r)].at(0) != std::byte{0};
    any = any || announced;
    if (announced && r != group_.rank()) ++expected;
  }
  if (expected == 0) {
    check(MPI_Cancel(&state_->incoming), "MPI_Cancel");
    check(MPI_Wait(&state_->incoming, MPI_STATUS_IGNORE), "MPI_Wait");
  } else {
    check(MPI_Wait(&state_->incoming, MPI_STATUS_IGNORE), "MPI_Wait");
    for (int k = 1; k < expected; ++k) {
      int value = 0;
      check(MPI_Recv(&value, 1, MPI_INT, MPI_ANY_SOURCE, kStopTag, group_.impl().notices, MPI_STATUS_IGNORE),
            "MPI_Recv");
    }
  }
  if (!state_->outgoing.empty()) {
    check(
        MPI_Waitall(static_cast<int>(state_->outgoing.size()), state_->outgoing.data(), MPI_STATUSES_IGNORE),
        "MPI_Waitall");
  }
  state_->outgoing.clear();
  return any;
}

#else  // without MPI every group has one process

std::vector<std::vector<std::byte>> allGather(const ProcessGroup& /*group*/,
                                              const std::vector<std::byte>& mine) {
  return {mine};
}

int agree(int value, const ProcessGroup* /*group*/) {
  return value;
}

struct StopNotices::State {};
StopNotices::StopNotices(const ProcessGroup& group) : group_(group), state_(std::make_unique<State>()) {}
StopNotices::~StopNotices() = default;
bool StopNotices::peerStopped() {
  return false;
}
void StopNotices::announce() {}
bool StopNotices::finish() {
  return false;
}

#endif

}  // namespace detail

}  // namespace dloplan
