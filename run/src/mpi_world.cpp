#include "demcal/run/mpi_world.hpp"

#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <thread>

#ifdef DEMCAL_HAVE_MPI
#include <mpi.h>
#endif

namespace demcal::run::mpi {

namespace {

bool g_active = false;
int g_rank = 0, g_size = 1, g_local_size = 1;

// A launcher's rank variable: OpenMPI's mpirun, PMIx (OpenMPI 4+, Slurm's srun --mpi=pmix),
// PMI-1/2 (MPICH's hydra, srun --mpi=pmi2).
bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"}) {
    if (std::getenv(v) != nullptr) {
      return true;
    }
  }
  return false;
}

}  // namespace

bool built_with_mpi() {
#ifdef DEMCAL_HAVE_MPI
  return true;
#else
  return false;
#endif
}

#ifdef DEMCAL_HAVE_MPI

Session::Session(int& argc, char**& argv) {
  if (!launched()) {
    return;
  }
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  g_active = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  MPI_Comm node;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g_rank, MPI_INFO_NULL, &node);
  MPI_Comm_size(node, &g_local_size);
  MPI_Comm_free(&node);
  if (provided < MPI_THREAD_MULTIPLE && g_size > 1) {
    if (g_rank == 0) {
      std::fprintf(stderr,
                   "demcal: error: the MPI library does not support MPI_THREAD_MULTIPLE, which "
                   "demcal needs to run tests on several threads of a rank\n");
    }
    MPI_Abort(MPI_COMM_WORLD, 2);
  }
}

Session::~Session() {
  if (g_active) {
    MPI_Finalize();
  }
  g_active = false;
}

int broadcast(int value) {
  if (g_active) {
    MPI_Bcast(&value, 1, MPI_INT, 0, MPI_COMM_WORLD);
  }
  return value;
}

std::vector<int> all_gather(int value) {
  std::vector<int> all(static_cast<std::size_t>(g_size), value);
  if (g_active) {
    MPI_Allgather(&value, 1, MPI_INT, all.data(), 1, MPI_INT, MPI_COMM_WORLD);
  }
  return all;
}

void send(int dest, int tag, const std::vector<unsigned char>& bytes) {
  if (!g_active) {
    throw std::runtime_error("mpi::send without MPI");
  }
  if (bytes.size() > static_cast<std::size_t>(INT_MAX)) {
    throw std::runtime_error("message of " + std::to_string(bytes.size()) +
                             " bytes is larger than one MPI message can be (2 GiB)");
  }
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

std::vector<unsigned char> receive(int source, int tag) {
  if (!g_active) {
    throw std::runtime_error("mpi::receive without MPI");
  }
  MPI_Message message;
  MPI_Status status;
  for (int flag = 0;;) {
    MPI_Improbe(source, tag, MPI_COMM_WORLD, &flag, &message, &status);
    if (flag) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  std::vector<unsigned char> bytes(static_cast<std::size_t>(count));
  MPI_Mrecv(bytes.data(), count, MPI_BYTE, &message, MPI_STATUS_IGNORE);
  return bytes;
}

void abort(int code) {
  if (g_active) {
    MPI_Abort(MPI_COMM_WORLD, code);
  }
  std::_Exit(code);
}

#else  // one rank

Session::Session(int&, char**&) {
  // Without MPI every rank of a launch would run the whole programme into the same file.
  const char* n = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (n == nullptr) n = std::getenv("PMI_SIZE");
  if (launched() && n != nullptr && std::atoi(n) > 1) {
    std::fprintf(stderr,
                 "demcal: error: started by an MPI launcher with %s ranks, but this demcal was "
                 "built without MPI (configure with libopenmpi-dev installed and DEMCAL_MPI=ON), "
                 "or run it without mpirun\n",
                 n);
    std::_Exit(2);
  }
}
Session::~Session() = default;
int broadcast(int value) {
  return value;
}
std::vector<int> all_gather(int value) {
  return {value};
}
void send(int, int, const std::vector<unsigned char>&) {
  throw std::runtime_error("mpi::send in a build without MPI");
}
std::vector<unsigned char> receive(int, int) {
  throw std::runtime_error("mpi::receive in a build without MPI");
}
void abort(int code) {
  std::_Exit(code);
}

#endif

std::string launch_prefix() {
  return g_size > 1 ? "mpirun -np " + std::to_string(g_size) + " " : "";
}

bool active() {
  return g_active;
}
int rank() {
  return g_rank;
}
int size() {
  return g_size;
}
int local_size() {
  return g_local_size;
}

}  // namespace demcal::run::mpi
