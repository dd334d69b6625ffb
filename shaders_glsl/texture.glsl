#version 330 core
// texture: base colour from an image (slot base) times unlit, Lambert or Blinn-Phong lighting (the
// declared choice `lighting`), optional tangent-space normal map (slot normal). Twin of
// softrender.materials.TextureShader; sampling state (filter, wrap, the uploaded mip chain) is set by glref.
#define BLINN
#include "common.glsl"

uniform int lighting;        // index of the choice: 0 unlit, 1 lambert, 2 blinn
uniform float uv_scale;
uniform float uv_offset;
uniform float normal_scale;
uniform float tangent_sign;  // -1 when the model matrix mirrors (the bitangent flips)
uniform sampler2D base_map;
uniform sampler2D normal_map;
uniform int has_base_map;
uniform int has_normal_map;

#if defined VERTEX_SHADER
in vec2 in_uv;
in vec4 in_tangent;          // model-space unit tangent, handedness in w
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
out vec2 v_uv;
out vec4 v_tangent;
void main() {
    vec4 world = world_position();
    gl_Position = view_proj * world;
    v_world = world.xyz;
    v_normal = world_normal();
    v_color = unlit_color();
    v_uv = in_uv * uv_scale + uv_offset;
    v_tangent = vec4(normalize(mat3(model) * in_tangent.xyz), in_tangent.w * tangent_sign);
}
#elif defined FRAGMENT_SHADER
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
in vec2 v_uv;
in vec4 v_tangent;
out vec4 frag_color;
void main() {
    vec3 color = v_color;
    float a = alpha;
    if (has_base_map != 0) {
        vec4 texel = texture(base_map, v_uv);
        color *= texel.rgb;
        a *= texel.a;
    }
    vec3 n = normalize(v_normal);
    if (has_normal_map != 0) {
        // tangent space: t made orthogonal to n, b = sign(w) n x t
        vec3 t = normalize(v_tangent.xyz - n * dot(n, v_tangent.xyz));
        vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
        vec3 m = texture(normal_map, v_uv).rgb * 2.0 - 1.0;
        m.xy *= normal_scale;
        n = normalize(t * m.x + b * m.y + n * m.z);
    }
    vec3 rgb;
    if (lighting == 0) {
        rgb = color;
    } else if (lighting == 1) {
        rgb = color * lambert(n, v_world);
    } else {
        vec3 diffuse, spec;
        blinn(n, v_world, diffuse, spec);
        rgb = color * diffuse + spec;
    }
    frag_color = clamp(vec4(rgb, surface_alpha(a, n, v_world)), 0.0, 1.0);
}
#endif
