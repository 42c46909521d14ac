#include <iostream>

#include "lvmagp/commands.hpp"

int main(int argc, char** argv) { return lvmagp::app::run(argc, argv, std::cout, std::cerr); }
