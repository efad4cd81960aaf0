// Keeps the gp layer's library non-empty until its first sources land.
namespace posemap::gp {}
