#version 430 core
// Full-screen passes of the order-independent transparency methods (glref/oit.py), one per
// OIT_PASS; the blend state that makes each an operator is set by the host, named below.
// Every read is a texelFetch of the same pixel.

#if defined VERTEX_SHADER
// One triangle covering the viewport.
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);
}

#elif defined FRAGMENT_SHADER
out vec4 frag_color;
uniform sampler2D oit_a;
uniform sampler2D oit_b;
uniform int oit_state;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(oit_a, px, 0);
#if OIT_PASS == 0
    // depth peeling, the pixels of a peeled layer whose fragment has blend state oit_state (the
    // host sets that state, so OpenGL's own blend stage blends the fragment's colour as a sorted
    // draw would); oit_b holds each pixel's state, -1 where nothing was peeled
    if (int(texelFetch(oit_b, px, 0).r) != oit_state)
        discard;
    frag_color = a;
#elif OIT_PASS == 1
    // premultiplied accumulation over the opaque colour (blend ONE, ONE_MINUS_SRC_ALPHA)
    if (a.a <= 0.0)
        discard;
    frag_color = a;
#elif OIT_PASS == 2
    // dual depth peeling: the front accumulation a over the back one b, then over the opaque
    // colour (blend ONE, ONE_MINUS_SRC_ALPHA)
    vec4 b = texelFetch(oit_b, px, 0);
    vec4 t = a + (1.0 - a.a) * b;
    if (t.a <= 0.0)
        discard;
    frag_color = t;
#elif OIT_PASS == 3
    // weighted blended: (sum c a w / sum a w, revealage), blend colour ONE_MINUS_SRC_ALPHA,
    // SRC_ALPHA and alpha ZERO, ONE: avg (1 - reveal) + dst reveal, the stored alpha kept
    float reveal = texelFetch(oit_b, px, 0).r;
    if (a.a == 0.0 && reveal == 1.0)
        discard;                             // nothing drawn here: the blend would keep dst anyway
    frag_color = vec4(a.rgb / max(a.a, 1e-5), reveal);
#endif
}
#endif
