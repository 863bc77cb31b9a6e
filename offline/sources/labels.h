#pragma once
// Object labels with synonyms and a small hierarchy, kept as data (offline/sources/labels.json,
// extendable by the user) so that adding a word never needs a rebuild.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace protofind {

// Lower case, words split on anything not a letter or digit ("Coffee-Mug 2" -> coffee mug 2).
std::vector<std::string> Tokenize(const std::string& text);
std::string JoinTokens(const std::vector<std::string>& tokens);
// English plural to singular for matching ("cups" -> "cup", "glasses" -> "glass", "dishes" ->
// "dish"); other words unchanged ("glass", "bus").
std::string Singular(const std::string& word);
// Tokenize, then Singular on every word: what names, tags and queries are compared as.
std::vector<std::string> MatchTokens(const std::string& text);
// Whether `phrase` stands in `tokens` as a contiguous run of whole words.
bool ContainsPhrase(const std::vector<std::string>& tokens, const std::vector<std::string>& phrase);

struct Label {
  std::string name;                   // canonical, lower case ("cooking pot")
  std::vector<std::string> synonyms;  // lower case phrases
  std::string parent;                 // canonical name of the parent, empty at the top
};

class LabelSet {
 public:
  // The labels shipped with protofind.
  static LabelSet Default();
  // Reads one labels file; InputError naming the file and the entry on a malformed one.
  static LabelSet FromFile(const std::filesystem::path& path);
  // Adds (or extends) labels from another set: synonyms are merged, a non-empty parent wins.
  void Merge(const LabelSet& other);

  // The canonical label a query means: the longest label or synonym that the query contains as
  // whole words ("large coffee mug" -> "mug"). Empty when the query names no known label.
  std::string Resolve(const std::string& query) const;
  // The phrases a source should search for: the query's label with its synonyms and the labels
  // below it (children's synonyms too). Without a known label, the query itself.
  std::vector<std::string> SearchPhrases(const std::string& query) const;
  // Words of the query that are not part of the label it resolves to ("large", "ceramic").
  std::vector<std::string> Qualifiers(const std::string& query) const;
  // Parent chain from the label up, the label first.
  std::vector<std::string> Ancestors(const std::string& label) const;
  bool Contains(const std::string& label) const { return labels_.count(label) > 0; }
  const std::map<std::string, Label>& labels() const { return labels_; }

 private:
  // The phrase of the label or synonym the query contains (longest), with the label it names.
  bool Match(const std::vector<std::string>& query_tokens, std::string* label, std::string* phrase) const;
  std::map<std::string, Label> labels_;
};

}  // namespace protofind
