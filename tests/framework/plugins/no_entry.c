/* Test fixture: a shared library without the aacher_plugin_entry symbol. */
int not_an_aacher_plugin(int x) { return x + 1; }
