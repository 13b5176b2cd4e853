// NetworkBuilder: the declarations. build() hands them to the compiler (compiler.hpp).
#include "hannibal/behavior/builder.hpp"

#include "compiler.hpp"

namespace hannibal::behavior {

NetworkBuilder::NetworkBuilder() : impl_(std::make_unique<Impl>()) {}
NetworkBuilder::~NetworkBuilder() = default;
NetworkBuilder::NetworkBuilder(NetworkBuilder&&) noexcept = default;
NetworkBuilder& NetworkBuilder::operator=(NetworkBuilder&&) noexcept = default;

NetworkBuilder& NetworkBuilder::afsm(std::string name, std::shared_ptr<const AfsmType> type,
                                     AfsmOptions opts) {
  if (!type) throw WiringError("AFSM '" + name + "' has no type");
  impl_->afsms.push_back(Impl::AfsmDecl{std::move(name), std::move(type), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::afsm(std::string name, const AfsmType& type, AfsmOptions opts) {
  auto& copy = impl_->copies[&type];
  if (!copy) copy = std::make_shared<const AfsmType>(type);
  return afsm(std::move(name), copy, std::move(opts));
}

NetworkBuilder& NetworkBuilder::behavior(std::string name, BehaviorOptions opts) {
  impl_->behaviors.push_back(Impl::BehDecl{std::move(name), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::sensor(std::string name, SensorOptions opts) {
  impl_->sensors.push_back(Impl::SensorDecl{std::move(name), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::actuator(std::string name, ActuatorOptions opts) {
  impl_->actuators.push_back(Impl::ActDecl{std::move(name), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::suppressor(std::string name, std::string on, Duration period) {
  if (period < Duration::zero())
    throw WiringError("suppressor '" + name + "' has a negative period");
  impl_->sups.push_back(Impl::NodeDecl{std::move(name), std::move(on), period});
  return *this;
}

NetworkBuilder& NetworkBuilder::inhibitor(std::string name, std::string on, Duration period) {
  if (period < Duration::zero())
    throw WiringError("inhibitor '" + name + "' has a negative period");
  impl_->inhs.push_back(Impl::NodeDecl{std::move(name), std::move(on), period});
  return *this;
}

NetworkBuilder& NetworkBuilder::connect(std::string from, std::string to, WireOptions opts) {
  impl_->conns.push_back(Impl::ConnDecl{std::move(from), std::move(to), opts});
  return *this;
}

NetworkBuilder& NetworkBuilder::connect(const std::string& from,
                                        std::initializer_list<std::string> to, WireOptions opts) {
  for (const auto& t : to) impl_->conns.push_back(Impl::ConnDecl{from, t, opts});
  return *this;
}

namespace compile {

// The phases, in order: resolve.cpp (checks and numbering), schedule.cpp (tick order),
// emit.cpp (the tables).
std::shared_ptr<detail::Compiled> Compiler::run() {
  collect_names();
  resolve_afsms();
  resolve_sups_inhs();
  resolve_behaviors();
  resolve_wires();
  assign_hosts();
  order();
  emit();
  return c_;
}

}  // namespace compile

Network NetworkBuilder::build(const BuildOptions& opts) const {
  compile::Compiler comp(*impl_, opts);
  return Network(comp.run());
}

}  // namespace hannibal::behavior
