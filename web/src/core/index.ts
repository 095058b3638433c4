/**
 * The web app's computational core: manifest checking, seeded noise, the diffusion schedule and
 * sampler (with seamless loops and the SDEdit start), feature decoding, forward kinematics, BVH
 * reading/writing, the ground plane and foot locking (contacts, ik, footlock). Pure TypeScript with no
 * DOM or runtime dependencies, so it runs in the page, in a Web Worker and under vitest alike.
 */
export * from './manifest';
export * from './rng';
export * from './diffusion';
export * from './sampler';
export * from './solver';
export * from './rotations';
export * from './features';
export * from './fk';
export * from './bvh';
export * from './bvhWriter';
export * from './motion';
export * from './smoothing';
export * from './ground';
export * from './loop';
export * from './sdedit';
export * from './contacts';
export * from './ik';
export * from './footlock';
export * from './resample';
export * from './exportOptions';
export * from './inpaint';
export * from './joins';
export * from './patched_nn';
export * from './takes';
