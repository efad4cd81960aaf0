// Keeps the synth layer's library non-empty until its first sources land.
namespace posemap::synth {}
