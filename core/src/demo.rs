//! Placeholder: the embedded demo generator is being written (helper task).
