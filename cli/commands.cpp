#include "cli/commands.h"

#include <string>
#include <utility>
#include <vector>

namespace wmfc::cli {

CLI::App* Registry::add(CLI::App& parent, const std::string& name, const std::string& description,
                        std::function<void()> action, CommandTraits traits) {
  CLI::App* sub = parent.add_subcommand(name, description);
  if (action) commands_.push_back({sub, std::move(action), traits});
  return sub;
}

const Registry::Command* Registry::selected() const {
  for (const Command& c : commands_) {
    if (!c.app->parsed()) continue;
    bool child_parsed = false;
    for (const auto* child : c.app->get_subcommands({}))
      child_parsed |= child->parsed();
    if (!child_parsed) return &c;
  }
  return nullptr;
}

CommandTraits Registry::selected_traits() const {
  const Command* c = selected();
  return c ? c->traits : CommandTraits{};
}

std::string Registry::data_parallel_names() const {
  std::vector<std::string> names;
  for (const Command& c : commands_) {
    if (!c.traits.data_parallel) continue;
    const CLI::App* parent = c.app->get_parent();
    const bool nested = parent != nullptr && parent->get_parent() != nullptr;
    names.push_back(nested ? parent->get_name() + " " + c.app->get_name() : c.app->get_name());
  }
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return out;
}

bool Registry::run_selected() const {
  const Command* c = selected();
  if (!c) return false;
  c->action();
  return true;
}

}  // namespace wmfc::cli
