#pragma once
// What `unfurl CMD --help` says beyond the option list: a paragraph on what the command does,
// copy-paste examples, the group each option is listed in, and the options renamed so that a word
// means one thing in every command (the old spellings still work, with a warning).
#include <string>
#include <string_view>
#include <vector>

namespace unfurl::cli {

struct CommandHelp {
  std::string_view description;            ///< one paragraph
  std::vector<std::string_view> examples;  ///< whole command lines
};
/// The help of a command ("render", "ppm import", ...); an empty one for an unknown name.
const CommandHelp& commandHelp(std::string_view command);

/// Option groups, in the order --help lists them.
inline constexpr std::string_view kOptionGroups[] = {"inputs", "method", "output", "performance", "other"};
/// The group an option is listed in ("other" for one no group names).
std::string_view optionGroup(std::string_view option);

/// An option's old spelling in a command, and what it is called now.
struct RenamedOption {
  std::string_view command;  ///< where the old spelling was used ("render", "merge", ...)
  std::string_view oldName;
  std::string_view newName;
};
/// Every rename (the README lists the same table).
const std::vector<RenamedOption>& renamedOptions();

}  // namespace unfurl::cli
