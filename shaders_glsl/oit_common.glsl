// Shared by the order-independent transparency epilogues (glref/oit.py): the 24-bit depth of a
// fragment, and the opaque depth it must be in front of.

// The opaque pass's depth buffer (a DEPTH_COMPONENT24 copy), read with texelFetch.
uniform sampler2D oit_opaque_depth;

// The value a 24-bit depth buffer stores for window depth z: Mesa llvmpipe scales in float and
// rounds to the nearest integer (lp_build_clamped_float_to_unsigned_norm for 24 bits); checked
// bit for bit against the depth buffer by tests/glref/test_oit.py.
uint oit_depth24(float z) {
    return uint(round(clamp(z, 0.0, 1.0) * 16777215.0));
}

// The opaque depth at this fragment's pixel, as the 24-bit integer the depth buffer holds.
uint oit_opaque_depth24() {
    return uint(round(texelFetch(oit_opaque_depth, ivec2(gl_FragCoord.xy), 0).r * 16777215.0));
}
