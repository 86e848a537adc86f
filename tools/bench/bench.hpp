#pragma once
// stride_bench subcommands: one source file each, registered in kSubcommands (main.cpp).
// A subcommand gets the arguments after its name and prints one JSON object per line per case.

namespace stride::bench {

int runPlanner(int argc, char** argv);
int runPerception(int argc, char** argv);
int runLmtr(int argc, char** argv);
int runWbc(int argc, char** argv);

struct Subcommand {
  const char* name;
  const char* help;
  int (*run)(int argc, char** argv);
};

}  // namespace stride::bench
