#include "client/command_list.h"

#include <utility>

namespace riser::client {

CommandList ServiceCommandList() {
  CommandList list;
  list.push_back(NewSubmitCommand());
  list.push_back(NewStatusCommand());
  list.push_back(NewWatchCommand());
  list.push_back(NewRunsCommand());
  list.push_back(NewCancelCommand());
  list.push_back(NewMetricsCommand());
  list.push_back(NewEnsembleCommand());
  list.push_back(NewDownloadCommand());
  return list;
}

CommandList AllCommands() {
  CommandList list;
  list.push_back(NewValidateCommand());
  list.push_back(NewAnalyzeCommand());
  list.push_back(NewReportCommand());
  list.push_back(NewReproduceCommand());
  for (auto& command : ServiceCommandList()) list.push_back(std::move(command));
  return list;
}

CommandSet::CommandSet(CLI::App& app, CommandList commands) : commands_(std::move(commands)) {
  for (const auto& command : commands_) command->Register(app);
}

std::optional<int> CommandSet::Run(std::ostream& out, std::ostream& err) {
  for (const auto& command : commands_) {
    if (command->Chosen()) return command->Run(out, err);
  }
  return std::nullopt;
}

}  // namespace riser::client
