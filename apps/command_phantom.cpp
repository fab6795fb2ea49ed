// unfurl phantom -o DIR: the synthetic scroll phantom (segments with ground truth, CT volume,
// ground-truth ink), written by phantom::writePhantom.
#include <cstdio>
#include <filesystem>

#include "cli.hpp"
#include "phantom_common.hpp"
#include "unfurl/phantom/demo.hpp"

namespace unfurl::cli {

int runPhantom(const std::vector<std::string>& arguments) {
  Args args("phantom", "-o DIR [phantom options]", phantomOptions());
  if (!args.parse(arguments, 0, 0)) return kExitOk;
  if (!args.has("output")) throw UsageError("missing -o DIR");
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path dir = args.value("output", "unfurl-demo");
  const phantom::PhantomSetup setup = phantomSetupFromArgs(args);
  const double start = nowSeconds();
  ProgressBar bar(!args.quiet());
  const phantom::PhantomRun run = phantom::writePhantom(dir, setup, bar.progress());
  bar.finish();
  const double seconds = nowSeconds() - start;
  if (args.json()) {
    printJson(phantomJson(dir, run, {}, seconds));
    return kExitOk;
  }
  printPhantomSummary(out, dir, run);
  char line[400];
  std::snprintf(line, sizeof line, "done in %.2f s, wrote %s", seconds, (dir / "phantom.json").c_str());
  out.say(line);
  return kExitOk;
}

}  // namespace unfurl::cli
