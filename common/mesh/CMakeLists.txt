# owned by its component; filled in as it lands
