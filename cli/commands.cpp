#include "cli/commands.h"

#include <utility>

namespace wmfc::cli {

CLI::App* Registry::add(CLI::App& parent, const std::string& name, const std::string& description,
                        std::function<void()> action) {
  CLI::App* sub = parent.add_subcommand(name, description);
  if (action) actions_.emplace_back(sub, std::move(action));
  return sub;
}

bool Registry::run_selected() const {
  for (const auto& [sub, action] : actions_) {
    if (!sub->parsed()) continue;
    bool child_parsed = false;
    for (const auto* child : sub->get_subcommands({}))
      child_parsed |= child->parsed();
    if (child_parsed) continue;
    action();
    return true;
  }
  return false;
}

}  // namespace wmfc::cli
