#version 430 core
// Per-pixel linked lists (Yang et al. 2010), OpenGL 4.3: the epilogue of a twin's fragment shader.
// Every fragment in front of the opaque depth takes a node from the atomic counter and pushes it
// on its pixel's list (atomicExchange on the head). Nodes past the capacity are counted and not
// stored: the host reads the counter back and reports how many the frame needed.
// glref/oit.py's OitNode layout (std430, 32 bytes): colour, 24-bit depth, draw, primitive, next.
#include "oit_common.glsl"

struct OitNode {
    vec4 color;
    uint depth;   // the 24-bit depth
    uint draw;    // position of the draw in the frame's transparent drawing order
    uint prim;    // gl_PrimitiveID: with draw, the submission order of equal depths
    uint next;    // the next node of the pixel's list, 0xFFFFFFFF at the end
};

layout(std430, binding = 0) coherent buffer OitHeads { uint oit_heads[]; };
layout(std430, binding = 1) coherent buffer OitCounter { uint oit_count; };
layout(std430, binding = 2) writeonly buffer OitNodes { OitNode oit_nodes[]; };

uniform uint oit_capacity;
uniform uint oit_draw;
uniform int oit_width;

void main() {
    shade_main();
    uint z24 = oit_depth24(gl_FragCoord.z);
    if (z24 >= oit_opaque_depth24())
        discard;
    uint n = atomicAdd(oit_count, 1u);
    if (n >= oit_capacity)
        return;
    ivec2 px = ivec2(gl_FragCoord.xy);
    uint head = atomicExchange(oit_heads[px.y * oit_width + px.x], n);
    oit_nodes[n] = OitNode(frag_color, z24, oit_draw, uint(gl_PrimitiveID), head);
}
