// unfurl-mpi batch MANIFEST.json: the manifest, the assignment of its jobs to ranks (small ones
// whole on one rank, large ones split into units over every rank) and the summary's records.

#include "mpi_batch.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <sstream>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::cli::mpi {

namespace {

std::string jobName(const Json& job, std::size_t index) {
  return job.contains("name") && job["name"].is_string() ? job["name"].get<std::string>()
                                                         : "job " + std::to_string(index);
}

}  // namespace

std::vector<BatchJob> readManifest(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path.string() + ": cannot read the manifest");
  Json manifest;
  try {
    manifest = Json::parse(in);
  } catch (const Json::exception& e) {  // parse errors, and number overflow (out_of_range 406)
    throw InvalidInputError(path.string() + ": not JSON: " + e.what());
  }
  if (!manifest.is_object() || !manifest.contains("jobs") || !manifest["jobs"].is_array()) {
    throw InvalidInputError(path.string() + ": a manifest is an object with a \"jobs\" array");
  }
  std::vector<BatchJob> jobs;
  for (std::size_t i = 0; i < manifest["jobs"].size(); ++i) {
    const Json& job = manifest["jobs"][i];
    const std::string where = path.string() + ": jobs[" + std::to_string(i) + "]";
    if (!job.is_object()) throw InvalidInputError(where + ": not an object");
    BatchJob b;
    b.name = jobName(job, i);
    for (const char* key : {"volume", "segment"}) {
      if (!job.contains(key) || !job[key].is_string()) {
        throw InvalidInputError(where + ": \"" + key + "\" (a path) is missing or not a string");
      }
    }
    if (!(job.contains("output") && job["output"].is_string()) &&
        !(job.contains("layers") && job["layers"].is_string())) {
      throw InvalidInputError(where + ": \"output\" or \"layers\" (a path) is missing or not a string");
    }
    b.arguments = {"--volume", job["volume"].get<std::string>(), "--mesh", job["segment"].get<std::string>()};
    b.segment = job["segment"].get<std::string>();
    if (job.contains("split")) {
      if (!job["split"].is_boolean()) throw InvalidInputError(where + ": \"split\" must be true or false");
      b.split = job["split"].get<bool>();
    }
    if (job.contains("layers")) {
      b.output = job["layers"].get<std::string>();
      b.arguments.insert(b.arguments.end(), {"--layers", job["layers"].get<std::string>()});
    }
    if (job.contains("output")) {
      b.output = job["output"].get<std::string>();
      b.arguments.insert(b.arguments.end(), {"-o", job["output"].get<std::string>()});
    }
    // "options": render's options, as {"scale": 2, "clamp-to-neighbours": true} or as arguments.
    if (job.contains("options")) {
      const Json& o = job["options"];
      if (o.is_object()) {
        for (const auto& [key, value] : o.items()) {
          if (value.is_boolean()) {
            if (value.get<bool>()) b.arguments.push_back("--" + key);
          } else if (value.is_string()) {
            b.arguments.insert(b.arguments.end(), {"--" + key, value.get<std::string>()});
          } else if (value.is_number()) {
            b.arguments.insert(b.arguments.end(), {"--" + key, value.dump()});
          } else {
            throw InvalidInputError(where + ": options." + key + " must be a string, a number or a boolean");
          }
        }
      } else if (o.is_array()) {
        for (const Json& a : o) {
          if (!a.is_string()) throw InvalidInputError(where + ": options as a list must be strings");
          b.arguments.push_back(a.get<std::string>());
        }
      } else {
        throw InvalidInputError(where + ": \"options\" must be an object or a list of arguments");
      }
    }
    for (std::size_t k = 0; k + 1 < b.arguments.size(); ++k) {
      if (b.arguments[k] != "--scale") continue;
      try {
        b.scale = std::stod(b.arguments[k + 1]);
      } catch (const std::exception&) {
        throw InvalidInputError(where + ": --scale '" + b.arguments[k + 1] + "' is not a number");
      }
    }
    for (const std::string& a : b.arguments) {
      if (a == "--json" || a == "--quiet" || a == "-q" || a == "--help" || a == "-h") {
        throw InvalidInputError(where + ": " + a + " is the batch's own option, not a job's");
      }
    }
    jobs.push_back(std::move(b));
  }
  if (jobs.empty()) throw InvalidInputError(path.string() + ": the manifest has no jobs");
  return jobs;
}

std::vector<int> assignBatchJobs(const std::vector<BatchJob>& jobs, int ranks, double splitPixels,
                                 std::vector<double>& estimates) {
  estimates.assign(jobs.size(), 0.0);
  std::vector<int> owner(jobs.size(), -1);
  std::vector<std::size_t> whole;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (jobs[i].split == true) continue;
    try {
      estimates[i] = segment::totalArea(segment::readMesh(jobs[i].segment).mesh) * jobs[i].scale * jobs[i].scale;
    } catch (const Error& e) {
      throw Error(e.status(), "job " + std::to_string(i) + " (" + jobs[i].name + "): " + e.what());
    }
    if (jobs[i].split == false || estimates[i] < splitPixels) whole.push_back(i);
  }
  // Largest first, each to the least loaded rank (ties: the lowest rank): deterministic.
  std::stable_sort(whole.begin(), whole.end(),
                   [&](std::size_t a, std::size_t b) { return estimates[a] > estimates[b]; });
  std::vector<double> load(std::size_t(std::max(ranks, 1)), 0.0);
  for (std::size_t i : whole) {
    const auto least = std::min_element(load.begin(), load.end());
    owner[i] = int(least - load.begin());
    *least += estimates[i];
  }
  // Then, while it shortens the batch, one whole job of the busiest rank is split instead (every
  // rank then carries 1/ranks of it): the makespan is the busiest rank's whole jobs plus the
  // split jobs' share. 7 jobs of sizes 1, 1, 1, 1, 1, 1, 0.5 on 2 ranks: 3.5 against 3 → the 0.5
  // job split: 3.25 each.
  double splitShare = 0.0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (owner[i] < 0) splitShare += estimates[i] / double(load.size());
  }
  for (;;) {
    const int busiest = int(std::max_element(load.begin(), load.end()) - load.begin());
    const double makespan = load[std::size_t(busiest)] + splitShare;
    double best = makespan;
    std::size_t bestJob = jobs.size();
    for (std::size_t i : whole) {
      if (owner[i] != busiest || jobs[i].split == false) continue;
      double others = load[std::size_t(busiest)] - estimates[i];
      for (std::size_t r = 0; r < load.size(); ++r) {
        if (int(r) != busiest) others = std::max(others, load[r]);
      }
      const double candidate = others + splitShare + estimates[i] / double(load.size());
      if (candidate < best) best = candidate, bestJob = i;
    }
    if (bestJob == jobs.size()) break;
    load[std::size_t(busiest)] -= estimates[bestJob];
    splitShare += estimates[bestJob] / double(load.size());
    owner[bestJob] = -1;
  }
  return owner;
}

Json batchJobRecord(const BatchJob& job, const Json& summary) {
  Json r;
  r["name"] = job.name;
  r["skipped"] = false;
  r["arguments"] = job.arguments;
  // "flatten": the method that ran and how it ended (converged, iterations), as in `render --json`.
  for (const char* key : {"output", "width", "height", "covered_pixels", "samples", "bytes_read", "units",
                          "units_per_rank", "render_seconds", "seconds", "warnings", "flatten", "orientation"}) {
    if (summary.contains(key)) r[key] = summary[key];
  }
  return r;
}

std::string batchTable(const Json& records) {
  std::ostringstream out;
  char line[400];
  std::snprintf(line, sizeof line, "%-20s %6s %10s %12s %12s %8s %10s  %s\n", "job", "rank", "seconds", "pixels",
                "MB read", "units", "warnings", "output");
  out << line;
  for (const Json& r : records) {
    // rank: the one that rendered a whole job, "all" for a job split over every rank.
    const std::string rank = !r.contains("rank")     ? "-"
                             : r["rank"].is_string() ? r["rank"].get<std::string>()
                                                     : std::to_string(r["rank"].get<int>());
    std::snprintf(
        line, sizeof line, "%-20s %6s %10.2f %12llu %12.1f %8d %10zu  %s\n", r["name"].get<std::string>().c_str(),
        rank.c_str(), r.value("seconds", 0.0), r.value("covered_pixels", 0ull),
        double(r.value("bytes_read", 0ull)) / 1e6, r.value("units", 0),
        r.contains("warnings") ? r["warnings"].size() : std::size_t(0),
        (r.value("output", std::string()) + (r.value("skipped", false) ? " (skipped: it exists)" : "")).c_str());
    out << line;
  }
  return out.str();
}

}  // namespace unfurl::cli::mpi
