// Replaced by the evaluation library (issue 5).
namespace stepover::eval {}
