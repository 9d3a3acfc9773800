#pragma once

#include <memory>

namespace dloplan {

// The processes that plan together: every rank of MPI_COMM_WORLD when the program was started
// by mpirun and the library was built with MPI (DLOPLAN_MPI), or this process alone. The
// planner splits the sequence search and the refinement's systems over them
// (PlannerOptions::processes, docs/scaling.md); every process ends with the same plan. No MPI
// type appears here, so that a program built against the library never needs MPI's headers.
class ProcessGroup {
 public:
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;
  ProcessGroup(ProcessGroup&&) = delete;
  ProcessGroup& operator=(ProcessGroup&&) = delete;
  ~ProcessGroup();  // MPI_Finalize, if this group called MPI_Init

  // This process alone: no MPI, whatever the environment.
  static std::unique_ptr<ProcessGroup> single();
  // MPI_COMM_WORLD when launchedByMpirun() (MPI_Init here, or the caller's if MPI runs
  // already), else this process alone. Throws InputError when mpirun started more than one
  // process but the library was built without MPI: each would plan alone and write the file.
  static std::unique_ptr<ProcessGroup> fromEnvironment();
  // Whether mpirun (OpenMPI, MPICH, or any PMIx launcher) started this process, read from the
  // environment; and its rank there (0 when not). Needs no MPI.
  static bool launchedByMpirun();
  static int launcherRank();
  // Whether the library was built with MPI.
  static bool available();

  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }
  [[nodiscard]] bool leader() const { return rank_ == 0; }
  [[nodiscard]] bool distributed() const { return size_ > 1; }

  // What the group exchanged so far (for docs/scaling.md): collective calls, bytes this process
  // received in them, and the seconds it spent inside them (waiting for the others included).
  struct Traffic {
    long long collectives = 0;
    double bytes_received = 0.0;
    double seconds = 0.0;
  };
  [[nodiscard]] const Traffic& traffic() const { return traffic_; }

  // Ends every process of the group with `code` (MPI_Abort): a process that fails alone must
  // not leave the others waiting in a collective for ever.
  [[noreturn]] void abort(int code) const;

  class Impl;  // src/common/process_group.cpp
  [[nodiscard]] Impl& impl() const { return *impl_; }

 private:
  ProcessGroup();
  std::unique_ptr<Impl> impl_;
  int rank_ = 0;
  int size_ = 1;
  mutable Traffic traffic_;
  friend class Impl;
};

}  // namespace dloplan
