#pragma once
/// A minimal JSON value for the calibration reports (writing only; objects keep insertion order).
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace dem::calib {

class Json {
 public:
  enum class Kind { Null, Bool, Number, String, Array, Object };
  Json() = default;
  Json(std::nullptr_t) {}
  Json(bool b) : kind_(Kind::Bool), b_(b) {}
  Json(double x) : kind_(Kind::Number), x_(x) {}
  Json(int x) : kind_(Kind::Number), x_(x) {}
  Json(long x) : kind_(Kind::Number), x_(static_cast<double>(x)) {}
  Json(std::size_t x) : kind_(Kind::Number), x_(static_cast<double>(x)) {}
  Json(const char* s) : kind_(Kind::String), s_(s) {}
  Json(std::string s) : kind_(Kind::String), s_(std::move(s)) {}
  Json(const std::vector<double>& v) : kind_(Kind::Array) {
    for (double x : v) a_.emplace_back(x);
  }
  Json(const std::vector<std::string>& v) : kind_(Kind::Array) {
    for (const auto& x : v) a_.emplace_back(x);
  }
  static Json array() {
    Json j;
    j.kind_ = Kind::Array;
    return j;
  }
  static Json object() {
    Json j;
    j.kind_ = Kind::Object;
    return j;
  }
  /// Object member (created, or replaced when it exists).
  Json& operator[](const std::string& k) {
    kind_ = Kind::Object;
    for (auto& [kk, v] : o_)
      if (kk == k) return v;
    o_.emplace_back(k, Json());
    return o_.back().second;
  }
  void push(Json v) {
    kind_ = Kind::Array;
    a_.push_back(std::move(v));
  }
  std::string dump(int indent = 1) const {
    std::string s;
    write(s, indent, 0);
    s += "\n";
    return s;
  }

 private:
  static void esc(std::string& out, const std::string& s) {
    out += '"';
    for (unsigned char c : s) {
      if (c == '"') out += "\\\"";
      else if (c == '\\') out += "\\\\";
      else if (c == '\n') out += "\\n";
      else if (c == '\t') out += "\\t";
      else if (c < 0x20) {
        char b[8];
        std::snprintf(b, sizeof b, "\\u%04x", c);
        out += b;
      } else out += static_cast<char>(c);
    }
    out += '"';
  }
  void write(std::string& out, int ind, int lvl) const {
    const std::string pad(ind * (lvl + 1), ' '), pad0(ind * lvl, ' ');
    switch (kind_) {
      case Kind::Null: out += "null"; break;
      case Kind::Bool: out += b_ ? "true" : "false"; break;
      case Kind::Number: {
        if (!std::isfinite(x_)) {
          out += "null";
        } else {
          char b[32];
          std::snprintf(b, sizeof b, "%.10g", x_);
          out += b;
        }
        break;
      }
      case Kind::String: esc(out, s_); break;
      case Kind::Array: {
        bool scalars = true;
        for (const auto& v : a_) scalars &= v.kind_ != Kind::Array && v.kind_ != Kind::Object;
        out += "[";
        for (std::size_t i = 0; i < a_.size(); ++i) {
          if (i) out += ",";
          if (!scalars) out += "\n" + pad;
          else if (i) out += " ";
          a_[i].write(out, ind, lvl + 1);
        }
        if (!scalars && !a_.empty()) out += "\n" + pad0;
        out += "]";
        break;
      }
      case Kind::Object: {
        out += "{";
        for (std::size_t i = 0; i < o_.size(); ++i) {
          out += (i ? ",\n" : "\n") + pad;
          esc(out, o_[i].first);
          out += ": ";
          o_[i].second.write(out, ind, lvl + 1);
        }
        if (!o_.empty()) out += "\n" + pad0;
        out += "}";
        break;
      }
    }
  }
  Kind kind_ = Kind::Null;
  bool b_ = false;
  double x_ = 0;
  std::string s_;
  std::vector<Json> a_;
  std::vector<std::pair<std::string, Json>> o_;
};

}  // namespace dem::calib
