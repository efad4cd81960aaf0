// Keeps the maps layer's library non-empty until its first sources land.
namespace posemap::maps {}
