#pragma once
// The protofind subcommands: each declares its flags on a typed options struct and calls the
// stage's library function; main() only dispatches (common/cli.h).
#include <string>
#include <vector>

#include "common/cli.h"

namespace protofind {

std::vector<Command> OfflineCommands(const std::string& command_line);

}  // namespace protofind
