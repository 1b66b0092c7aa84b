"""The CPU arithmetic llvmpipe's bits depend on: float32 FMA, 2x2 quad differences, x86 routines, denormal flags."""
