#pragma once
// MPI for `demcal simulate` over the ranks of a launcher (mpirun, srun). Built with MPI when CMake
// finds it (option DEMCAL_MPI, DEMCAL_HAVE_MPI); without it the same calls are those of one rank.
// MPI is initialised only when a launcher started the process (its environment names a rank), so
// a plain `demcal` never touches MPI, under any build.
//
// Messages are byte strings addressed by rank and tag. Receiving polls (MPI_Iprobe and a short
// sleep) instead of blocking in MPI, whose blocking receive spins a core that a test needs.
#include <stdexcept>
#include <string>
#include <vector>

namespace demcal::run::mpi {

// Initialises MPI (MPI_THREAD_MULTIPLE: several threads of a rank send and receive) when a
// launcher started this process, and finalises it on destruction. One per process, in main().
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

// Whether this build has MPI, and whether this process runs under it (a Session initialised it).
[[nodiscard]] bool built_with_mpi();
[[nodiscard]] bool active();
// This rank and the number of ranks (0 and 1 when not active).
[[nodiscard]] int rank();
[[nodiscard]] int size();
// Ranks on this rank's node (shared-memory domain); 1 when not active.
[[nodiscard]] int local_size();

// "mpirun -np K " when running on K > 1 ranks, else "": the start of a command line to print
// (the resume hint).
[[nodiscard]] std::string launch_prefix();

// Collectives over all ranks (no-ops for one rank).
[[nodiscard]] int broadcast(int value);                // rank 0's value
[[nodiscard]] std::vector<int> all_gather(int value);  // every rank's value, by rank
void send(int dest, int tag, const std::vector<unsigned char>& bytes);
// Waits for the next message from `source` with `tag`. Throws std::runtime_error when not active.
[[nodiscard]] std::vector<unsigned char> receive(int source, int tag);
// Ends every rank at once (MPI_Abort): for a failure that leaves other ranks waiting.
[[noreturn]] void abort(int code);

}  // namespace demcal::run::mpi
