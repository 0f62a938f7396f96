// Buffer-reference types the shaders address the pool and the frame's records through.
#ifndef TESSERA_SHADERS_BUFFERS_H
#define TESSERA_SHADERS_BUFFERS_H
#extension GL_EXT_buffer_reference : require

layout(buffer_reference, std430, buffer_reference_align = 4) buffer Words { uint words[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer DrawJobs { DrawJob jobs[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer DrawChunks { DrawChunk chunks[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer SkinChunks { SkinChunk chunks[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer Floats { float values[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer Vec4s { vec4 values[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) writeonly buffer OutFloats { float values[]; };

#endif
