// The truth file of dem_calibrate --synthesize, as --identify reads it (loop.hpp).
#include <fstream>

#include "loop.hpp"

namespace dem::calib::loop {

TruthFile read_truth_file(const std::string& path, const Config& base) {
  const std::string what = "--identify: truth file '" + path + "'";
  std::ifstream f(path);
  if (!f) throw InputError(what + " cannot be read");
  TruthFile t;
  t.path = path;
  try {
    const Json j = Json::parse(f);
    auto need = [&](const char* k) -> const Json& {
      if (!j.contains(k)) throw InputError(what + " has no '" + k + "' (write it with dem_calibrate --synthesize)");
      return j.at(k);
    };
    const Json& tp = need("truth_parameters");
    if (!tp.is_object()) throw InputError(what + ": 'truth_parameters' is not an object");
    t.model = model_from_json(tp, base, what);
    if (j.contains("sample_seeds")) {
      for (const auto& x : j.at("sample_seeds")) t.seeds.push_back(static_cast<long>(x.get<double>()));
    } else {
      t.seeds.push_back(static_cast<long>(need("sample_seed").get<double>()));
    }
    if (t.seeds.empty()) throw InputError(what + ": 'sample_seeds' is empty");
    if (j.contains("effect_context")) t.sigma_ref_kPa = j.at("effect_context").value("sigma_ref_kPa", 0.0);
  } catch (const Json::exception& e) {
    throw InputError(what + ": " + e.what());
  }
  return t;
}

}  // namespace dem::calib::loop
