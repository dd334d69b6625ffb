#version 430 core
// Per-pixel linked lists, the resolve: a compute shader, one invocation per pixel. Each pixel
// gathers its list, sorts it back to front (equal depths: the earlier draw and primitive first, as
// the software A-buffer's stable sort) and blends all of it (no per-pixel limit, as the software
// A-buffer), each fragment over the opaque colour with its own draw's blend state, in the integer arithmetic of
// llvmpipe's RGBA8 blending that softrender.merge.blend_into emulates: unorm8 operands, products
// round(a b / 255), saturating sums, min and max ignoring the factors. The colour image is read
// and written in place (no blending).
//
// Why a compute shader: as a full-screen fragment pass, the list loops came out wrong on llvmpipe
// (Mesa 22.3) in the 4 x 4 blocks a primitive covers only partly, here along the diagonal where
// the clipped full-screen triangle splits in two. The dispatch covers whole work groups; the
// invocations beyond the image run the same code on an empty list (no early return, so every
// invocation of a group stays active) and their image accesses fall outside, which GL ignores.

layout(local_size_x = 8, local_size_y = 8) in;

#define OIT_END 0xFFFFFFFFu

struct OitNode {
    vec4 color;
    uint depth;
    uint draw;
    uint prim;
    uint next;
};

// glBlendFuncSeparate / glBlendEquationSeparate / glBlendColor of one draw, as
// softrender.blend.BlendState.codes: factors (src, dst, src_alpha, dst_alpha), equations (rgb, alpha)
struct OitBlend {
    ivec4 factors;
    ivec4 equations;
    vec4 constant;
};

layout(std430, binding = 0) readonly buffer OitHeads { uint oit_heads[]; };
layout(std430, binding = 2) readonly buffer OitNodes { OitNode oit_nodes[]; };
layout(std430, binding = 3) readonly buffer OitBlends { OitBlend oit_blends[]; };

layout(rgba8, binding = 0) uniform image2D oit_color;  // the opaque colour, blended in place
uniform int oit_width;
uniform int oit_height;

// x to unorm8 as llvmpipe converts a colour: clamp to [0, 1], times 255 in float, round to
// nearest even (softrender.pipeline.merge._unorm8)
int unorm8(float x) {
    return int(roundEven(clamp(x, 0.0, 1.0) * 255.0));
}

// a * b / 255 for unorm8 a and b as llvmpipe's lp_build_mul_norm computes it: t = a b,
// (t + (t >> 8) + 128) >> 8 (softrender.pipeline.merge._mul; not always round(a b / 255))
int mul8(int a, int b) {
    int t = a * b;
    return (t + (t >> 8) + 128) >> 8;
}

int factor(int code, int sc, int sa, int dc, int da, int kc, int ka, bool alpha_channel) {
    switch (code) {
    case 0: return 0;
    case 1: return 255;
    case 2: return sc;
    case 3: return 255 - sc;
    case 4: return dc;
    case 5: return 255 - dc;
    case 6: return sa;
    case 7: return 255 - sa;
    case 8: return da;
    case 9: return 255 - da;
    case 10: return kc;
    case 11: return 255 - kc;
    case 12: return ka;
    case 13: return 255 - ka;
    default: return alpha_channel ? 255 : min(sa, 255 - da);  // 14: src_alpha_saturate
    }
}

int equation(int eq, int s, int S, int d, int D) {
    int r;
    if (eq == 0) r = mul8(s, S) + mul8(d, D);
    else if (eq == 1) r = mul8(s, S) - mul8(d, D);
    else if (eq == 2) r = mul8(d, D) - mul8(s, S);
    else if (eq == 3) r = min(s, d);
    else r = max(s, d);
    return clamp(r, 0, 255);
}

// one channel: source s, destination d, constant k; the factors' codes fs, fd; the equation eq
int channel(int s, int d, int k, int sa, int da, int ka, int fs, int fd, int eq, bool alpha_channel) {
    int S = factor(fs, s, sa, d, da, k, ka, alpha_channel);
    int D = factor(fd, s, sa, d, da, k, ka, alpha_channel);
    return equation(eq, s, S, d, D);
}

// The channels are written out one by one: a loop over them with dynamic component indexing,
// reading the state from shader storage, came out wrong on llvmpipe (Mesa 22.3).
ivec4 blend(ivec4 dst, vec4 src, OitBlend st) {
    ivec4 s = ivec4(unorm8(src.r), unorm8(src.g), unorm8(src.b), unorm8(src.a));
    ivec4 k = ivec4(unorm8(st.constant.r), unorm8(st.constant.g), unorm8(st.constant.b), unorm8(st.constant.a));
    ivec4 f = st.factors;
    ivec2 e = st.equations.xy;
    return ivec4(channel(s.r, dst.r, k.r, s.a, dst.a, k.a, f.x, f.y, e.x, false),
                 channel(s.g, dst.g, k.g, s.a, dst.a, k.a, f.x, f.y, e.x, false),
                 channel(s.b, dst.b, k.b, s.a, dst.a, k.a, f.x, f.y, e.x, false),
                 channel(s.a, dst.a, k.a, s.a, dst.a, k.a, f.z, f.w, e.y, true));
}

// whether node a is blended before node b: farther first, equal depths in submission order
// (draw, then primitive; the node index only separates the fragments of one primitive that a
// line-mode pixel can get twice)
bool before(uint a, uint b) {
    OitNode x = oit_nodes[a], y = oit_nodes[b];
    if (x.depth != y.depth) return x.depth > y.depth;
    if (x.draw != y.draw) return x.draw < y.draw;
    if (x.prim != y.prim) return x.prim < y.prim;
    return a < b;
}

// The list is sorted by selection: each step walks it for the first node after the previous one.
// No local arrays: an insertion sort into a per-invocation array came out wrong on llvmpipe (as
// the fragment-shader version did). O(n^2) reads for a list of n.
void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    bool inside = px.x < oit_width && px.y < oit_height;
    uint head = inside ? oit_heads[px.y * oit_width + px.x] : OIT_END;
    int n = 0;
    for (uint node = head; node != OIT_END; node = oit_nodes[node].next)
        ++n;
    ivec4 dst = ivec4(round(imageLoad(oit_color, px) * 255.0));
    uint prev = OIT_END;
    for (int step = 0; step < n; ++step) {
        uint best = OIT_END;
        for (uint node = head; node != OIT_END; node = oit_nodes[node].next) {
            if ((prev == OIT_END || before(prev, node)) && (best == OIT_END || before(node, best)))
                best = node;
        }
        prev = best;
        dst = blend(dst, oit_nodes[best].color, oit_blends[oit_nodes[best].draw]);
    }
    if (n > 0)
        imageStore(oit_color, px, vec4(dst) / 255.0);
}
