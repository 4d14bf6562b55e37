// interp as one process or as N ranks under MPI (Open MPI's mpirun, Slurm's srun): the same
// binary either way. Work that splits (projection layers, index token blocks, evaluation
// episodes) is cut into units, the units into one contiguous share per rank balanced by cost,
// and finished units travel to rank 0 as MPI messages, so no shared filesystem is needed. Rank 0
// alone writes outputs and prints progress.
//
// Every rank passes through the same collective steps (collective(), broadcast(), gather()) in the
// same order. An error inside one of them, on any rank, is printed once by rank 0, naming the rank
// (or as it is, when every rank failed alike), and every rank then throws Reported and exits with
// the same status. Started without a launcher, or built without MPI, the process is rank 0 of 1
// and these steps cost nothing.
#pragma once

#include <cstdint>
#include <exception>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace interp::dist {

// Starts MPI when a launcher started this process (mpirun, mpiexec or srun set its environment);
// otherwise, or when built without MPI, this is rank 0 of 1. Call first thing in main. A rank
// that shares its host's cores with other ranks is limited to its share of them
// (core::available_cores(), which "--threads 0", every core, means).
void init(int* argc, char*** argv);
// The exit status every rank agrees on (the largest any rank had); ends MPI. Call last in main.
int finish(int status);

// Ends every rank at once (MPI_Abort): for an error outside the collective steps, which the other
// ranks cannot learn of.
[[noreturn]] void abort_all(int status);

bool built_with_mpi();
int rank();
int ranks();
inline bool is_root() { return rank() == 0; }

// An error that rank 0 has already printed: the process exits with `status` and says nothing.
struct Reported : std::exception {
    int status = 1;
    explicit Reported(int s) : status(s) {}
    const char* what() const noexcept override { return "reported by rank 0"; }
};

// The exit status an exception stands for: 2 for a usage error (CLI11's), 1 otherwise.
int status_of(const std::exception_ptr& error);

// Runs fn on every rank (fn may do different things on rank 0), then agrees on the outcome: if fn
// threw anywhere, rank 0 rethrows its own error when every rank failed with the same message,
// else throws "rank R: message"; the other ranks throw Reported.
void collective(const std::function<void()>& fn);

// The bytes rank 0 passes, on every rank.
std::string broadcast(const std::string& bytes);

// Rank r's share [begin, end) of units 0 .. costs.size() - 1: contiguous, cut where the running
// cost crosses r / ranks of the total, so that shares cost alike rather than count alike.
std::pair<int64_t, int64_t> share(const std::vector<double>& costs, int rank, int ranks);

// Hands one finished unit to rank 0; callable from any thread of the work. Throws Stopped when
// another rank has failed, so that the work ends early.
using Emit = std::function<void(int64_t unit, std::string&& bytes)>;
struct Stopped : std::exception {
    const char* what() const noexcept override { return "stopped: another rank failed"; }
};

// The distributed map, called on every rank: work(begin, end, emit) computes the rank's share
// (share(costs, ...)) and emits each unit's result once (or the results of a run of its units as
// one, under any of their numbers). On rank 0, deliver(unit, bytes) receives every unit
// of every rank, one call at a time, in the order they arrive (its own as they are emitted, the
// others' from a receiving thread); on other ranks it is never called. An error in work or deliver
// stops every rank's work and is agreed as in collective().
void gather(const std::vector<double>& costs, const std::function<void(int64_t begin, int64_t end, const Emit& emit)>& work,
            const std::function<void(int64_t unit, std::string&& bytes)>& deliver);

// The episode farm of `interp sim`, `eval` and `train-rl`: gather over `n` units of equal cost
// (a suite's episodes share its step limit), each rank's share spread over `threads` threads one
// unit at a time (parallel_for), unit(j) computing unit j's bytes. The same results, delivered in
// any order, for any number of ranks and threads; the earliest failing unit's error on one rank
// reads as on one thread.
void gather_units(int64_t n, int threads, const std::function<std::string(int64_t unit)>& unit,
                  const std::function<void(int64_t unit, std::string&& bytes)>& deliver);

// The threads each unit of gather_units(n, threads, ...) may use for work of its own (an OpenVLA
// policy's forward passes): core::threads_each of the units this rank runs at once. A lone
// episode on a 2-core machine gets both cores, where one thread would leave the other idle and
// take twice as long. Sized once for the call's n: a farm's last few units keep one thread each.
int cores_per_unit(int64_t n, int threads);

}  // namespace interp::dist
