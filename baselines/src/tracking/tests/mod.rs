mod pd;
mod step1;
mod step2;
mod support;
