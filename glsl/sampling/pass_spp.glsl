// pass_spp: M, the samples each pixel takes in this pass. A uniform, so that one program
// serves every M (the centre and the edge passes of a render, a test's sweep over M); a
// constant where the sampler sizes arrays by M: then the caller defines SPP
// (fsgl/sampling/registry.py, Sampler.compiles_spp).
#ifdef SPP
const int pass_spp = SPP;
#else
uniform int pass_spp;
#endif
