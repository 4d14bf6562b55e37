#include "src/dist/cluster.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include <sched.h>

#include <CLI/CLI.hpp>

#include "src/core/error.h"
#include "src/core/threads.h"

#ifdef INTERP_HAVE_MPI
// The C interface only: MPI's C++ bindings are deprecated (and live in another library).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace interp::dist {

namespace {

struct World {
    bool mpi = false;
    int rank = 0, ranks = 1;
};
World world;

std::string message_of(const std::exception_ptr& error) {
    try {
        std::rethrow_exception(error);
    } catch (const std::exception& e) {
        return e.what();
    } catch (...) {
        return "unknown error";
    }
}

// A launcher started this process as one of several: Open MPI's mpirun, a PMIx server (srun
// --mpi=pmix, prterun) or a PMI-1/2 one (MPICH's hydra, srun --mpi=pmi2).
bool launched() {
    for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
        if (std::getenv(name)) return true;
    return false;
}

#ifdef INTERP_HAVE_MPI

// Message tags of gather(): a result's header (unit, bytes), its data in pieces, a rank's final
// word (done, failed or stopped), and rank 0's request to stop.
enum Tag : int { kResultHead = 11, kResultData = 12, kFinal = 13, kStop = 14 };
enum Final : int { kDone = 0, kFailed = 1, kStoppedEarly = 2 };
constexpr size_t kPiece = size_t(1) << 30;  // MPI counts are ints: large results go in pieces

void check(int code, const char* what) {
    if (code == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int length = 0;
    MPI_Error_string(code, text, &length);
    fail("MPI: ", what, ": ", std::string(text, length));
}

void send_bytes(const std::string& bytes, int to, int tag) {
    for (size_t at = 0; at < bytes.size(); at += kPiece)
        check(MPI_Send(bytes.data() + at, static_cast<int>(std::min(kPiece, bytes.size() - at)), MPI_BYTE, to, tag, MPI_COMM_WORLD),
              "send");
}

void recv_bytes(std::string& bytes, int from, int tag) {
    for (size_t at = 0; at < bytes.size(); at += kPiece)
        check(MPI_Recv(bytes.data() + at, static_cast<int>(std::min(kPiece, bytes.size() - at)), MPI_BYTE, from, tag, MPI_COMM_WORLD,
                       MPI_STATUS_IGNORE),
              "receive");
}

// Every rank's exit status and message, then the verdict: nothing when no rank failed.
void agree(const std::exception_ptr& error) {
    const int n = world.ranks;
    const int status = error ? status_of(error) : 0;
    std::vector<int> statuses(n);
    check(MPI_Allgather(&status, 1, MPI_INT, statuses.data(), 1, MPI_INT, MPI_COMM_WORLD), "allgather");
    if (std::all_of(statuses.begin(), statuses.end(), [](int s) { return s == 0; })) return;

    const std::string message = error ? message_of(error) : "";
    const int length = static_cast<int>(message.size());
    std::vector<int> lengths(n), offsets(n + 1, 0);
    check(MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, MPI_COMM_WORLD), "allgather");
    for (int r = 0; r < n; ++r) offsets[r + 1] = offsets[r] + lengths[r];
    std::string all(offsets[n], '\0');
    check(MPI_Allgatherv(message.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, MPI_COMM_WORLD),
          "allgatherv");
    auto message_of_rank = [&](int r) { return all.substr(offsets[r], lengths[r]); };

    std::vector<int> failed;
    for (int r = 0; r < n; ++r)
        if (statuses[r] != 0) failed.push_back(r);
    bool alike = static_cast<int>(failed.size()) == n;
    for (int r = 1; alike && r < n; ++r) alike = message_of_rank(r) == message_of_rank(0) && statuses[r] == statuses[0];
    if (alike) {
        if (world.rank == 0) std::rethrow_exception(error);  // printed as a one-process run prints it
        throw Reported(statuses[0]);
    }
    if (world.rank != 0) throw Reported(1);
    std::string others;
    for (size_t i = 1; i < failed.size(); ++i) others += cat(i > 1 ? ", " : "", failed[i]);
    fail("rank ", failed[0], ": ", message_of_rank(failed[0]),
         failed.size() > 1 ? cat(" (rank", failed.size() > 2 ? "s " : " ", others, " failed too)") : "");
}

void gather_root(int64_t begin, int64_t end, const std::function<void(int64_t, int64_t, const Emit&)>& work,
                 const std::function<void(int64_t, std::string&&)>& deliver) {
    const int n = world.ranks;
    std::mutex deliver_mutex, error_mutex;
    std::exception_ptr error;  // rank 0's first, of its work or of deliver
    std::atomic<bool> stop{false};
    auto fail_with = [&](std::exception_ptr e) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::move(e);
        stop = true;
    };
    const Emit emit = [&](int64_t unit, std::string&& bytes) {
        if (stop) throw Stopped();
        std::lock_guard<std::mutex> lock(deliver_mutex);
        deliver(unit, std::move(bytes));
    };

    // The receiving thread is the only one of rank 0 that calls MPI while the work runs.
    std::vector<uint8_t> stop_sent(n, 0);
    std::thread receiver([&] {
        std::vector<uint8_t> final(n, 0);
        int pending = n - 1;
        try {
            while (pending > 0) {
                if (stop)
                    for (int r = 1; r < n; ++r)
                        if (!final[r] && !stop_sent[r]) {
                            check(MPI_Send(nullptr, 0, MPI_BYTE, r, kStop, MPI_COMM_WORLD), "send");
                            stop_sent[r] = 1;
                        }
                int flag = 0;
                MPI_Status st;
                check(MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "probe");
                if (!flag) {
                    std::this_thread::sleep_for(std::chrono::microseconds(500));
                    continue;
                }
                const int from = st.MPI_SOURCE;
                if (st.MPI_TAG == kResultHead) {
                    int64_t head[2];
                    check(MPI_Recv(head, 2, MPI_INT64_T, from, kResultHead, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "receive");
                    std::string bytes(static_cast<size_t>(head[1]), '\0');
                    recv_bytes(bytes, from, kResultData);
                    if (stop) continue;  // the job is failing: what arrives is not used
                    try {
                        std::lock_guard<std::mutex> lock(deliver_mutex);
                        deliver(head[0], std::move(bytes));
                    } catch (...) {
                        fail_with(std::current_exception());
                    }
                } else if (st.MPI_TAG == kFinal) {
                    int word = kDone;
                    check(MPI_Recv(&word, 1, MPI_INT, from, kFinal, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "receive");
                    final[from] = 1;
                    --pending;
                    if (word == kFailed) stop = true;
                } else {
                    fail("MPI: an unexpected message (tag ", st.MPI_TAG, ") from rank ", from);
                }
            }
        } catch (...) {
            // MPI itself failed: the job cannot end in agreement.
            std::fprintf(stderr, "interp: rank 0: %s\n", message_of(std::current_exception()).c_str());
            MPI_Abort(MPI_COMM_WORLD, 1);
        }
    });
    try {
        work(begin, end, emit);
    } catch (const Stopped&) {
    } catch (...) {
        fail_with(std::current_exception());
    }
    receiver.join();
    // Each rank learns whether a stop request is on its way to it, so that it can take it in.
    check(MPI_Bcast(stop_sent.data(), n, MPI_BYTE, 0, MPI_COMM_WORLD), "broadcast");
    agree(error);
}

void gather_worker(int64_t begin, int64_t end, const std::function<void(int64_t, int64_t, const Emit&)>& work) {
    std::mutex mpi_mutex;
    bool stop_taken = false, stopped = false;
    const Emit emit = [&](int64_t unit, std::string&& bytes) {
        std::lock_guard<std::mutex> lock(mpi_mutex);
        if (stopped) throw Stopped();
        int flag = 0;
        check(MPI_Iprobe(0, kStop, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE), "probe");
        if (flag) {
            check(MPI_Recv(nullptr, 0, MPI_BYTE, 0, kStop, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "receive");
            stop_taken = stopped = true;
            throw Stopped();
        }
        const int64_t head[2] = {unit, static_cast<int64_t>(bytes.size())};
        check(MPI_Send(head, 2, MPI_INT64_T, 0, kResultHead, MPI_COMM_WORLD), "send");
        send_bytes(bytes, 0, kResultData);
    };
    int word = kDone;
    std::exception_ptr error;
    try {
        work(begin, end, emit);
    } catch (const Stopped&) {
        word = kStoppedEarly;
    } catch (...) {
        error = std::current_exception();
        word = kFailed;
    }
    check(MPI_Send(&word, 1, MPI_INT, 0, kFinal, MPI_COMM_WORLD), "send");
    std::vector<uint8_t> stop_sent(world.ranks, 0);
    check(MPI_Bcast(stop_sent.data(), world.ranks, MPI_BYTE, 0, MPI_COMM_WORLD), "broadcast");
    if (stop_sent[world.rank] && !stop_taken)
        check(MPI_Recv(nullptr, 0, MPI_BYTE, 0, kStop, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "receive");
    agree(error);
}

// This rank's share of its host's cores: each core of its affinity counted as 1 / (the ranks on
// this host that may run on it). Ranks bound to a core each (mpirun's default for 2) get theirs;
// N unbound ranks on a host get 1/N of it each. Collective: every rank calls it from init().
int cores_of_rank() {
    MPI_Comm host;
    check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &host), "split by host");
    cpu_set_t own;
    CPU_ZERO(&own);
    if (sched_getaffinity(0, sizeof own, &own) != 0) CPU_ZERO(&own);
    int size = 1;
    MPI_Comm_size(host, &size);
    std::vector<cpu_set_t> all(static_cast<size_t>(size));
    check(MPI_Allgather(&own, sizeof own, MPI_BYTE, all.data(), sizeof own, MPI_BYTE, host), "allgather");
    MPI_Comm_free(&host);
    double share = 0;
    for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
        if (!CPU_ISSET(cpu, &own)) continue;
        int holders = 0;
        for (const cpu_set_t& s : all) holders += CPU_ISSET(cpu, &s) ? 1 : 0;
        share += 1.0 / holders;
    }
    return std::max(1, static_cast<int>(share + 1e-9));
}

#endif  // INTERP_HAVE_MPI

}  // namespace

void init(int* argc, char*** argv) {
#ifdef INTERP_HAVE_MPI
    if (!launched()) return;
    int provided = 0;
    // Serialized: rank 0's receiving thread and the work's threads call MPI, one at a time.
    if (MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS) {
        std::fprintf(stderr, "interp: MPI_Init_thread failed\n");
        std::exit(1);
    }
    world.mpi = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &world.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &world.ranks);
    if (provided < MPI_THREAD_SERIALIZED) {
        if (world.rank == 0) std::fprintf(stderr, "interp: this MPI library does not allow threads to call it (MPI_THREAD_SERIALIZED)\n");
        MPI_Finalize();
        std::exit(1);
    }
    show_warnings(world.rank == 0);
    core::limit_cores(cores_of_rank());
#else
    (void)argc, (void)argv;
    if (!launched()) return;
    // Each of the launcher's processes would do the whole job alone: refuse, said once.
    const char* rank = nullptr;
    for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
        if (!rank) rank = std::getenv(name);
    if (!rank || std::string(rank) == "0")
        std::fprintf(stderr, "interp: started by an MPI launcher, but this interp was built without MPI: run it without "
                             "mpirun, or install libopenmpi-dev (scripts/setup.sh) and rebuild\n");
    std::exit(1);
#endif
}

int finish(int status) {
#ifdef INTERP_HAVE_MPI
    if (world.mpi) {
        int agreed = status;
        MPI_Allreduce(&status, &agreed, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
        MPI_Finalize();
        return agreed;
    }
#endif
    return status;
}

void abort_all(int status) {
#ifdef INTERP_HAVE_MPI
    if (world.mpi) MPI_Abort(MPI_COMM_WORLD, status);
#endif
    std::exit(status);
}

bool built_with_mpi() {
#ifdef INTERP_HAVE_MPI
    return true;
#else
    return false;
#endif
}

int rank() { return world.rank; }
int ranks() { return world.ranks; }

int status_of(const std::exception_ptr& error) {
    try {
        std::rethrow_exception(error);
    } catch (const Reported& r) {
        return r.status;
    } catch (const CLI::ParseError& e) {
        return e.get_exit_code() == 0 ? 0 : 2;
    } catch (...) {
        return 1;
    }
}

void collective(const std::function<void()>& fn) {
    if (world.ranks == 1) return fn();
    std::exception_ptr error;
    try {
        fn();
    } catch (...) {
        error = std::current_exception();
    }
#ifdef INTERP_HAVE_MPI
    agree(error);
#endif
}

std::string broadcast(const std::string& bytes) {
    if (world.ranks == 1) return bytes;
    std::string out;
#ifdef INTERP_HAVE_MPI
    uint64_t size = bytes.size();
    check(MPI_Bcast(&size, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "broadcast");
    out = world.rank == 0 ? bytes : std::string(size, '\0');
    for (size_t at = 0; at < size; at += kPiece)
        check(MPI_Bcast(out.data() + at, static_cast<int>(std::min<size_t>(kPiece, size - at)), MPI_BYTE, 0, MPI_COMM_WORLD),
              "broadcast");
#endif
    return out;
}

std::pair<int64_t, int64_t> share(const std::vector<double>& costs, int rank, int ranks) {
    const int64_t n = static_cast<int64_t>(costs.size());
    std::vector<double> prefix(n + 1, 0.0);
    for (int64_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + costs[i];
    auto cut = [&](int r) -> int64_t {
        if (r <= 0) return 0;
        if (r >= ranks) return n;
        const double target = prefix[n] * r / ranks;
        int64_t i = std::lower_bound(prefix.begin(), prefix.end(), target) - prefix.begin();
        if (i > 0 && target - prefix[i - 1] < prefix[i] - target) --i;  // the nearer of the two cuts
        return i;
    };
    return {cut(rank), cut(rank + 1)};
}

void gather_units(int64_t n, int threads, const std::function<std::string(int64_t)>& unit,
                  const std::function<void(int64_t, std::string&&)>& deliver) {
    gather(
        std::vector<double>(n, 1.0),
        [&](int64_t begin, int64_t end, const Emit& emit) {
            parallel_for(end - begin, 1, threads, [&](int64_t j, int64_t) { emit(begin + j, unit(begin + j)); });
        },
        deliver);
}

int cores_per_unit(int64_t n, int threads) {
    const auto [begin, end] = share(std::vector<double>(std::max<int64_t>(0, n), 1.0), world.rank, world.ranks);
    return threads_each(std::min<int64_t>(threads, end - begin));
}

void gather(const std::vector<double>& costs, const std::function<void(int64_t, int64_t, const Emit&)>& work,
            const std::function<void(int64_t, std::string&&)>& deliver) {
    const auto [begin, end] = share(costs, world.rank, world.ranks);
    if (world.ranks == 1) {
        std::mutex deliver_mutex;
        work(begin, end, [&](int64_t unit, std::string&& bytes) {
            std::lock_guard<std::mutex> lock(deliver_mutex);
            deliver(unit, std::move(bytes));
        });
        return;
    }
#ifdef INTERP_HAVE_MPI
    if (world.rank == 0)
        gather_root(begin, end, work, deliver);
    else
        gather_worker(begin, end, work);
#endif
}

}  // namespace interp::dist
