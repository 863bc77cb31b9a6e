// protofind: the offline tool. Parsing and dispatch only; the work is in the stage libraries.
#include <string>

#include "common/cli.h"
#include "offline/commands.h"

int main(int argc, char** argv) {
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line += (i ? " " : "") + std::string(argv[i]);
  return protofind::RunCommandLine("protofind", "protofind: find an object known only by its name",
                                   protofind::OfflineCommands(command_line), argc, argv);
}
