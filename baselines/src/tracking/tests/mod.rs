mod controller;
mod fall;
mod gate;
mod pd;
mod spread;
mod step1;
mod step2;
mod support;
