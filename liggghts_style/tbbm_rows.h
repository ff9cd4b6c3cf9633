// The small input files of the tbbm fixes (particles, pairs, loads): rank 0 reads the file line by line
// (# comments and blank lines skipped) and turns each line's words into numbers; every rank then gets
// the same numbers, or the same message naming the file and the line, so all ranks stop alike.
#pragma once

#include <mpi.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tbbm_rows {

// parse(words, out) appends a line's numbers to out and returns "" or why the line is bad. Returns the
// numbers of every line in file order; on a bad file `error` holds "PATH line N: why" (or "PATH cannot
// be opened") on every rank and the result is empty.
template <class Parse>
std::vector<double> broadcast(const std::string &path, MPI_Comm world, Parse parse, std::string &error) {
  int me = 0;
  MPI_Comm_rank(world, &me);
  std::vector<double> flat;
  std::string bad;
  if (me == 0) {
    std::ifstream in(path.c_str());
    if (!in) bad = path + " cannot be opened";
    std::string line;
    for (int lineno = 1; bad.empty() && std::getline(in, line); lineno++) {
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      std::istringstream ls(line);
      std::vector<std::string> words;
      for (std::string w; ls >> w;) words.push_back(w);
      if (words.empty()) continue;
      const std::string why = parse(words, flat);
      if (!why.empty()) bad = path + " line " + std::to_string(lineno) + ": " + why;
    }
  }
  int n = static_cast<int>(bad.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, world);
  if (n > 0) {
    bad.resize(static_cast<size_t>(n));
    MPI_Bcast(&bad[0], n, MPI_CHAR, 0, world);
    error = bad;
    return std::vector<double>();
  }
  error.clear();
  n = static_cast<int>(flat.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, world);
  flat.resize(static_cast<size_t>(n));
  MPI_Bcast(flat.data(), n, MPI_DOUBLE, 0, world);
  return flat;
}

}  // namespace tbbm_rows
