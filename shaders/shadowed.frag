#version 330 core
// Blinn-Phong lighting with a shadow map: the directional light reaches only the fragments the light sees.
// The light's depth map is a render pass drawn from the light (its depth target), compared by a
// sampler2DShadow with linear filtering (four compares blended): nothing nearer the light covers a lit one.
in vec3 v_position_world;
in vec3 v_normal_world;
in vec3 v_color;

uniform vec3 eye_world;
uniform vec3 light_direction;      // the way the light travels, world space
uniform vec3 light_color;
uniform vec3 ambient;
uniform vec3 specular;
uniform float shininess;
uniform mat4 light_view_projection;   // world -> the light pass's clip space
uniform sampler2DShadow shadow_map;   // the light pass's depth target, compare_ref_to_texture
uniform float shadow_bias;

out vec4 frag_color;

void main() {
    vec3 n = normalize(v_normal_world);
    if (!gl_FrontFacing) n = -n;
    vec4 light_clip = light_view_projection * vec4(v_position_world, 1.0);
    vec3 p = light_clip.xyz / light_clip.w * 0.5 + 0.5;      // the light's window coordinates, in [0, 1]
    float lit = texture(shadow_map, vec3(p.xy, p.z - shadow_bias));
    vec3 to_light = normalize(-light_direction);
    vec3 to_eye = normalize(eye_world - v_position_world);
    float diffuse = max(dot(n, to_light), 0.0);
    vec3 h = normalize(to_light + to_eye);
    float spec = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), shininess) : 0.0;
    vec3 c = ambient * v_color + lit * light_color * (v_color * diffuse + specular * spec);
    frag_color = vec4(c, 1.0);
}
