// Uniforms and lighting shared by the built-in shaders; the twin of softrender/shading.py.
// Every name here is the name softrender.shading.object_uniforms gives the value.

#define MAX_LIGHTS 16
#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT 1

uniform mat4 model;
uniform mat4 view_proj;
uniform mat3 normal_matrix;
uniform vec3 eye;
uniform vec3 base_color;
uniform float alpha;
uniform int alpha_mode;  // 0: constant, 1: view_angle

// The fragment's alpha: the object's, or under alpha_mode = "view_angle" more opaque at grazing angles,
// 1 - (1 - alpha) |n.V| with V towards the eye (twin of softrender.shading.surface_alpha).
float surface_alpha(float a, vec3 n, vec3 p) {
    if (alpha_mode == 1)
        return 1.0 - (1.0 - a) * abs(dot(normalize(n), normalize(eye - p)));
    return a;
}

uniform vec3 ambient;
uniform int light_count;
uniform int light_type[MAX_LIGHTS];
uniform vec3 light_vector[MAX_LIGHTS];      // unit direction towards a directional light, or a point light's position
uniform vec3 light_color[MAX_LIGHTS];       // colour times intensity
uniform vec3 light_attenuation[MAX_LIGHTS]; // (constant, linear, quadratic)

// The unit direction from p towards light i, and the light arriving there.
void light_at(int i, vec3 p, out vec3 L, out vec3 c) {
    if (light_type[i] == LIGHT_DIRECTIONAL) {
        L = light_vector[i];
        c = light_color[i];
    } else {
        vec3 d = light_vector[i] - p;
        float dist = length(d);
        vec3 k = light_attenuation[i];
        L = d / max(dist, 1e-30);
        c = light_color[i] * (1.0 / (k.x + k.y * dist + k.z * dist * dist));
    }
}

// ambient + sum_l light_l * max(0, n.L)
vec3 lambert(vec3 n, vec3 p) {
    vec3 total = ambient;
    for (int i = 0; i < light_count; ++i) {
        vec3 L, c;
        light_at(i, p, L, c);
        total += c * max(dot(n, L), 0.0);
    }
    return total;
}

#ifdef BLINN
uniform float shininess;
uniform float specular;

// diffuse as lambert; specular * sum_l light_l * max(0, n.h)^shininess where n.L > 0
void blinn(vec3 n, vec3 p, out vec3 diffuse, out vec3 spec) {
    diffuse = ambient;
    spec = vec3(0.0);
    vec3 V = normalize(eye - p);
    for (int i = 0; i < light_count; ++i) {
        vec3 L, c;
        light_at(i, p, L, c);
        float ndl = dot(n, L);
        diffuse += c * max(ndl, 0.0);
        float ndh = max(dot(n, normalize(L + V)), 0.0);
        if (ndl > 0.0)
            spec += (specular * c) * pow(ndh, shininess);
    }
}
#endif

#if defined VERTEX_SHADER
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;

vec4 world_position() { return model * vec4(in_position, 1.0); }
vec3 world_normal() { return normalize(normal_matrix * in_normal); }
vec3 unlit_color() { return base_color * in_color; }
#endif
