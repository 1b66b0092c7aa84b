#version 330 core
// A quad over the whole screen, for a pass that shades every pixel once (deferred shading's lighting).
// The built-in "plane" mesh (x and z in [-0.5, 0.5]) stretched over clip space, no matrices. v_uv is the
// pixel's place on the screen in [0, 1], where a render pass's targets of the same view are read.
in vec4 vPosition;

out vec2 v_uv;

void main() {
    vec2 ndc = vPosition.xz * 2.0;
    v_uv = ndc * 0.5 + 0.5;
    gl_Position = vec4(ndc, 0.0, 1.0);
}
