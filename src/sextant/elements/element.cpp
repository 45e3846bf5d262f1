#include "sextant/elements/element.hpp"

namespace sextant {
namespace {
template <class T>
const Param<T>* find_param(const std::string& name) {
  for (const auto& p : T::params())
    if (p.spec.name == name) return &p;
  return nullptr;
}
template <class T>
std::string param_list() {
  std::string s;
  for (const auto& p : T::params()) s += (s.empty() ? "" : ", ") + p.spec.name;
  return s.empty() ? "none" : s;
}
template <class T, class = void>
struct HasProblem : std::false_type {};
template <class T>
struct HasProblem<T, std::void_t<decltype(std::declval<const T&>().problem())>> : std::true_type {};
}  // namespace

Element make_element(const std::string& kind, const std::string& name) {
  Element out;
  bool found = false;
  auto try_kind = [&](auto tag) {
    using T = decltype(tag);
    if (!found && kind == T::kind) {
      T e{};
      e.name = name;
      out = e;
      found = true;
    }
  };
  for_each_element_type(try_kind);
  if (!found) {
    std::string kinds;
    for (const auto& k : element_kinds()) kinds += (kinds.empty() ? "" : ", ") + k;
    throw InputError("unknown element type '" + kind + "' (" + kinds + ")");
  }
  return out;
}

double get_param(const Element& e, const std::string& param) {
  return std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        const Param<T>* p = find_param<T>(param);
        if (!p)
          throw InputError(std::string(T::kind) + " '" + x.name + "' has no parameter '" + param +
                           "' (parameters: " + param_list<T>() + ")");
        return p->get(x);
      },
      e);
}

void set_param(Element& e, const std::string& param, double value) {
  std::visit(
      [&](auto& x) {
        using T = std::decay_t<decltype(x)>;
        const Param<T>* p = find_param<T>(param);
        if (!p)
          throw InputError(std::string(T::kind) + " '" + x.name + "' has no parameter '" + param +
                           "' (parameters: " + param_list<T>() + ")");
        const std::string why = param_problem(p->spec, value);
        if (!why.empty())
          throw InputError("element '" + x.name + "' key '" + param + "' " + why +
                           (p->spec.unit.empty() || p->spec.unit == "1" ? "" : " (" + p->spec.unit + ")"));
        p->set(x, value);
      },
      e);
}

void param_values(const Element& e, std::vector<double>& out) {
  std::visit(
      [&](const auto& x) {
        for (const auto& p : std::decay_t<decltype(x)>::params()) out.push_back(p.get(x));
      },
      e);
}

double reversal_sign(const Element& e, const std::string& param) {
  return std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if (!find_param<T>(param))
          throw InputError(std::string(T::kind) + " '" + x.name + "' has no parameter '" + param + "'");
        return find_param<T>(param)->spec.reversal;
      },
      e);
}

Element counter_rotating_element(const Element& e, const Reference& ref) {
  Element out = e;
  std::visit(
      [&](auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (requires { x.resolve_defaults(ref); }) x.resolve_defaults(ref);
        for (const auto& p : T::params())
          if (p.spec.reversal < 0.0) p.set(x, 0.0 - p.get(x));  // 0.0 - v: no -0
      },
      out);
  return out;
}

std::string element_problem(const Element& e) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        // A line break in a name exported a PALS file sextant could not read back.
        for (char ch : x.name)
          if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f)
            return std::string(T::kind) + " '" + x.name + "': its name has a control character (a line break, a tab)";
        for (const auto& p : T::params()) {
          const std::string why = param_problem(p.spec, p.get(x));
          if (!why.empty()) return "element '" + x.name + "' key '" + p.spec.name + "' " + why;
        }
        if constexpr (HasProblem<T>::value) {
          const std::string why = x.problem();
          if (!why.empty()) return "element '" + x.name + "' (" + T::kind + "): " + why;
        }
        return "";
      },
      e);
}
}  // namespace sextant
